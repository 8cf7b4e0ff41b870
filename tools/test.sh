#!/usr/bin/env bash
# Installs what is missing (Chromium too, for the report's browser test), configures, builds
# (-j2) and runs the whole test suite.
#   tools/test.sh             the Release build in build/ and every test
#   tools/test.sh --sanitize  the torch-free layers (core, envs) and their tests, built with
#                             AddressSanitizer and UndefinedBehaviorSanitizer in build-sanitize/
#                             (Debian's libtorch is not instrumented, so the torch layers are left out)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
# The whole suite includes the report's headless-browser test: install Chromium for it too
# (ITORL_WITH_BROWSER=0 leaves it out; the test then skips).
ITORL_WITH_BROWSER=${ITORL_WITH_BROWSER:-1} tools/setup.sh
jobs=${ITORL_JOBS:-2}
if [ "${1:-}" = "--sanitize" ]; then
  build=${ITORL_SANITIZE_BUILD_DIR:-build-sanitize}
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DITORL_WITH_TORCH=OFF \
    -DITORL_SANITIZE=ON >/dev/null
  cmake --build "$build" -j"$jobs"
  cd "$build"
  # Leaks are reported too; a finding fails the test that made it.
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    LSAN_OPTIONS=suppressions=$root/tests/sanitizer/lsan.supp \
    ctest --output-on-failure -j"$jobs"
  exit 0
fi
[ $# -eq 0 ] || { echo "usage: tools/test.sh [--sanitize]" >&2; exit 2; }
build=${ITORL_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$jobs"
cd "$build"
ctest --output-on-failure -j"$jobs"
