#!/usr/bin/env bash
# Fuzzes one loader for a while (docs/RELIABILITY.md):
#   bash tools/fuzz.sh TARGET MINUTES      TARGET: wlt journal sh miss scene mesh env
#   bash tools/fuzz.sh merge TARGET        keep what the runs found, minimized, in the committed corpus
# The first run configures build-fuzz/ with clang (-DWL_FUZZ=ON: the library instrumented for
# coverage, ASan + UBSan) after tools/setup.sh has installed the packages. Each run works on
# build-fuzz/corpus/TARGET (seeded from tests/fuzz/corpus/TARGET), writes crashes, hangs and
# out-of-memory inputs to build-fuzz/findings/TARGET/, and its log to build-fuzz/logs/.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${FUZZ_BUILD_DIR:-$root/build-fuzz}
targets="wlt journal sh miss scene mesh env"
usage() { echo "usage: $0 TARGET MINUTES | $0 merge TARGET   (TARGET: $targets)" >&2; exit 2; }
[ $# -eq 2 ] || usage
if [ "$1" = merge ]; then mode=merge; target=$2; else mode=run; target=$1; minutes=$2; fi
case " $targets " in *" $target "*) ;; *) usage ;; esac
if [ "$mode" = run ] && ! [[ "$minutes" =~ ^[0-9]+$ ]]; then usage; fi

if [ ! -f "$build/CMakeCache.txt" ]; then
  CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DWL_FUZZ=ON \
    -DWL_CHECK_KERNELS=OFF >/dev/null
fi
cmake --build "$build" -j"$(nproc)" --target "fuzz_$target" >/dev/null
bin=$build/tests/fuzz_$target
corpus=$build/corpus/$target
seeds=$root/tests/fuzz/corpus/$target
mkdir -p "$corpus" "$build/findings/$target" "$build/logs" "$build/pocl-cache"
export POCL_CACHE_DIR=$build/pocl-cache
asan=detect_leaks=1:allocator_may_return_null=1
[ "$target" = env ] && asan=$asan:fast_unwind_on_malloc=0 # OIIO's PNG leak, tests/fuzz/lsan.supp
export ASAN_OPTIONS=${ASAN_OPTIONS:-$asan}
export LSAN_OPTIONS=suppressions=$root/tests/fuzz/lsan.supp:print_suppressions=0
case $target in
  scene) opts=(-max_len=16384 "-dict=$root/tests/fuzz/scene.dict") ;;
  mesh)  opts=(-max_len=8192 "-dict=$root/tests/fuzz/mesh.dict") ;;
  env)   opts=(-max_len=16384) ;;
  wlt)   opts=(-max_len=8192) ;;
  *)     opts=(-max_len=4096) ;;
esac

if [ "$mode" = merge ]; then
  # Everything the seeds and the working corpus cover, in the fewest inputs, back into the tree.
  tmp=$(mktemp -d)
  "$bin" -merge=1 "${opts[@]}" "$tmp" "$seeds" "$corpus" >"$build/logs/merge-$target.log" 2>&1
  # libFuzzer names what it keeps by the SHA-1 of its content: skip what the tree already has.
  declare -A have
  for f in "$seeds"/*; do have[$(sha1sum <"$f" | cut -c1-40)]=1; done
  n=0
  for f in "$tmp"/*; do
    [ -e "$f" ] || continue
    h=$(basename "$f")
    [ -n "${have[$h]:-}" ] && continue
    cp "$f" "$seeds/found-${h:0:16}"
    n=$((n + 1))
  done
  rm -rf "$tmp"
  echo "merge $target: $n new inputs in tests/fuzz/corpus/$target ($(ls "$seeds" | wc -l) in all)"
  exit 0
fi

log=$build/logs/$target-$(date +%Y%m%d-%H%M%S).log
echo "fuzz $target for $minutes min: $bin, corpus $corpus, log $log"
set +e
"$bin" "${opts[@]}" -timeout=10 -rss_limit_mb=3072 -max_total_time=$((minutes * 60)) \
  -print_final_stats=1 -artifact_prefix="$build/findings/$target/" "$corpus" "$seeds" >"$log" 2>&1
rc=$?
set -e
grep -E "^#[0-9]+ +DONE|stat::number_of_executed_units|stat::peak_rss_mb" "$log" || tail -5 "$log"
echo "fuzz $target: exit $rc; corpus $(ls "$corpus" | wc -l) inputs; findings $(ls "$build/findings/$target" | wc -l)"
exit $rc
