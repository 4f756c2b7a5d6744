#!/usr/bin/env bash
# The images of the e2e scenes, and a hash of each: the check that a change which should not
# change behaviour (a refactor) does not. Usage: tools/e2e_images.sh RELIGHT OUTDIR
# Run it with the binary from before and after; `diff OUTDIR1/sums OUTDIR2/sums` must be empty.
# Covers image mode (S = 1, 2; every selection; terms all and 1%), the SH baseline's errors,
# vertex mode (PLY colours, ray-cast images), the closed_box and plane scenes and the
# reference renderer. WL_E2E_PRECOMPUTE_ARGS (e.g. "--bits 16") is added to every precompute,
# to compare a build whose default changed with one from before.
set -euo pipefail
pre=${WL_E2E_PRECOMPUTE_ARGS:-}
relight=$(realpath "$1"); out=$2
src=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"; cd "$out"
r() { "$relight" "$@" >/dev/null; }
r env "$src/data/hdri/sunset.exr" --cube 16 -o sun.exr
for s in 1 2; do
  r precompute "$src/tests/e2e/sphere_cube.xml" -D envfile="$PWD/sun.exr" --cube 16 --samples $s \
    --sh 16 $pre -o T$s.wlt
  r render T$s.wlt --terms all -o T$s-all.exr
  for sel in magnitude transport area linear; do
    r render T$s.wlt --terms 1% --select $sel -o T$s-$sel.exr
  done
  r render T$s.wlt --terms 50 --exposure 1 -o T$s-50.png
  "$relight" bench T$s.wlt --terms 10,100 --reps 1 --csv T$s-bench.csv >/dev/null
  # Timing columns vary run to run; keep the others.
  python3 - T$s-bench.csv > T$s-bench.txt <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
keep = [k for k in rows[0] if not (k.endswith("_ms") or k.endswith("gbps") or k.endswith("ratio") or k in ("device",))]
print(",".join(keep))
for row in rows: print(",".join(row[k] for k in keep))
PY
  rm T$s-bench.csv
done
r reference "$src/tests/e2e/sphere_cube.xml" -D envfile="$PWD/sun.exr" --cube 16 -o ref.exr 2>/dev/null || true
for scene in closed_box plane; do
  r precompute "$src/tests/e2e/$scene.xml" -D envfile="$PWD/sun.exr" --cube 8 $pre -o $scene.wlt
  r render $scene.wlt --terms all -o $scene.exr
done
r precompute "$src/tests/e2e/vertex_spheres.xml" -D envfile="$PWD/sun.exr" --mode vertex --cube 8 --sh 9 $pre -o v.wlt
r render v.wlt --terms all -o v.ply
r render v.wlt --terms 10% --ply-colors srgb8 --exposure 1 -o v8.ply
r render v.wlt --terms all -o v.exr
r render v.wlt --terms 5% --size 64x32 --samples 3 -o v-wide.png
# Images by their pixels (an EXR also records when it was written), the rest by their bytes.
for f in *.exr *.png; do echo "$(iinfo --hash "$f" | sed -n 's/.*SHA-1: *//p')  $f"; done > sums
sha256sum *.ply *.txt >> sums
cat sums
