#!/usr/bin/env bash
# Installs what is missing, configures, builds (-j2) and runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
build=${ITORL_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"${ITORL_JOBS:-2}"
cd "$build"
ctest --output-on-failure -j"${ITORL_JOBS:-2}"
