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
ctest --test-dir "$root/build-asan" --output-on-failure -j2 -E '^stability_.*_cbs$'
