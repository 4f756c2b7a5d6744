#!/usr/bin/env bash
# The image error that 8-bit slabs add (docs/TRANSPORT.md, "8-bit slabs"): precomputes a scene at
# 16 bits, retiles it to 8 bits with several half bands, renders both under several environments
# at every term and at 200 magnitude terms, and prints each 8-bit render's relative L2 against the
# 16-bit one, then the 16-bit render's against `relight reference` (the threshold's own error).
# Usage: tools/bits_error.sh BUILD_DIR OUTDIR [RES [CUBE]]   (defaults: 128, 64; the bunny scene)
set -euo pipefail
build=$(realpath "$1"); out=$2; res=${3:-128}; cube=${4:-64}
src=$(cd "$(dirname "$0")/.." && pwd)
relight=$build/cli/relight; retile=$build/tests/wlt_retile; cmp=$build/tests/exr_compare
scene=$src/data/scenes/bunny.xml
mkdir -p "$out"; cd "$out"
"$relight" precompute "$scene" -D res="$res" --cube "$cube" --bits 16 -o b16.wlt >/dev/null
bands="0 1 2 4"
for h in $bands; do
  "$retile" b16.wlt b8h$h.wlt 4 0 8 "$h" >/dev/null 2>&1
  ln -sf b16.wlt.miss b8h$h.wlt.miss
done
rel() { "$cmp" diff "$1" "$2" | sed -n 's/^rel_l2=\([^ ]*\).*/\1/p'; }
printf "%-10s %5s" env terms; for h in $bands; do printf " %10s" "H=$h"; done; printf " %12s\n" "16-bit/ref"
for env in sunset forest courtyard night; do
  e=$src/data/hdri/$env.exr
  "$relight" reference "$scene" -D res="$res" --cube "$cube" --env "$e" -o ref-$env.exr >/dev/null 2>&1
  for terms in all 200; do
    "$relight" render b16.wlt --env "$e" --terms $terms --select magnitude -o 16-$env-$terms.exr >/dev/null
    printf "%-10s %5s" $env $terms
    for h in $bands; do
      "$relight" render b8h$h.wlt --env "$e" --terms $terms --select magnitude -o 8h$h-$env-$terms.exr >/dev/null
      printf " %10s" "$(rel 8h$h-$env-$terms.exr 16-$env-$terms.exr)"
    done
    if [ $terms = all ]; then printf " %12s\n" "$(rel 16-$env-all.exr ref-$env.exr)"; else echo; fi
  done
done
