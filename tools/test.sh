#!/usr/bin/env bash
# The whole test suite, as CI runs it: setup and build (tools/setup.sh), the ctest suite on
# PoCL, then the same suite built with AddressSanitizer and UndefinedBehaviorSanitizer.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/tools/setup.sh"
ctest --test-dir "$root/build" --output-on-failure -j2
BUILD_DIR="$root/build-asan" bash "$root/tools/setup.sh" -DWL_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo
# The sanitizers check host code; the kernels run inside PoCL uninstrumented, so the stability
# suite's second work-group method (cbs, identical host code) runs in the release pass only.
# LeakSanitizer's own tracer has crashed at a test's exit ("Tracer caught signal 11 ...
# LeakSanitizer has encountered a fatal error", seen twice in test_haar_strided under a fresh
# clone's load, never reproduced alone): that is the checker failing, not a finding. Only then the
# failed tests run once more, and they must pass; any other failure fails at once.
asan_log=$root/build-asan/Testing/Temporary/LastTest.log
if ! ctest --test-dir "$root/build-asan" --output-on-failure -j2 -E '^stability_.*_cbs$'; then
  grep -q "LeakSanitizer has encountered a fatal error" "$asan_log" || exit 1
  echo "test.sh: LeakSanitizer's tracer crashed (above); running the failed tests once more"
  ctest --test-dir "$root/build-asan" --output-on-failure --rerun-failed
fi
