#!/usr/bin/env bash
# tools/fuzz.sh [SECONDS] [TARGET...]: builds the libFuzzer targets (tests/fuzz/) with clang,
# ASan and UBSan in build-fuzz/, and runs each for SECONDS (default 60), ITORL_JOBS (default 2)
# at a time, from its seed corpus in tests/fuzz/corpus/<target>/.
#
# The corpus each run grows is kept in build-fuzz/corpus/<target>/ (the seeds in the tree stay
# as they are); a finding (crash, leak, timeout, uncaught exception) is written to
# build-fuzz/findings/<target>/ and makes the script exit 1. Replay one with
#   build-fuzz/tests/fuzz/<target> build-fuzz/findings/<target>/crash-...
# A single malloc up to 16 GB is let through (-malloc_limit_mb): libhdf5 1.10 allocates an
# object header's declared size before checking it against the file (8 GB for a damaged one;
# reserved, never touched, so resident memory stays small), which would otherwise stop every
# demo-file run at its first such input; resident memory is still capped at 4 GB. Reserving it
# under ASan takes about 17 s (1.6 s in the normal build), hence a 30 s timeout per input; the
# replay test (tests/test_fuzz_regressions.cpp) holds the normal build to 5 s.
# Targets: fuzz_demo_file (the demo-file reader), fuzz_config (the config loader with --set),
# fuzz_study_file (the suite file reader), fuzz_checkpoint (the checkpoint loader).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
seconds=${1:-60}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_demo_file fuzz_config fuzz_study_file fuzz_checkpoint)
jobs=${ITORL_JOBS:-2}

tools/setup.sh
# clang 14 and its libFuzzer/sanitizer runtimes (Debian bookworm's).
missing=()
for p in clang-14 libclang-rt-14-dev; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q '^install ok installed$' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "itorl fuzz: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  apt-cache show "${missing[0]}" >/dev/null 2>&1 || "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

build=${ITORL_FUZZ_BUILD_DIR:-build-fuzz}
cmake -S . -B "$build" -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DITORL_FUZZ=ON -DITORL_BUILD_TESTS=OFF \
  -DITORL_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$build" -j"$jobs" --target "${targets[@]}"

export ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS=suppressions=$root/tests/sanitizer/lsan.supp
# ITORL_FUZZ_KEEP_GOING=1: fuzz on past findings (libFuzzer's fork mode, one worker), each
# still written to findings/: for crashes inside a third-party library that itorl cannot catch
# or cheaply avoid (libhdf5's and libtorch's own, reported in benchmarks/RESULTS.md).
keep_going=()
[ "${ITORL_FUZZ_KEEP_GOING:-0}" = 1 ] &&
  keep_going=(-fork=1 -ignore_crashes=1 -ignore_ooms=1 -ignore_timeouts=1)
status=0
run() {
  local t=$1
  mkdir -p "$build/corpus/$t" "$build/findings/$t"
  [ -d "tests/fuzz/corpus/$t" ] && cp -n "tests/fuzz/corpus/$t"/* "$build/corpus/$t/" 2>/dev/null || true
  local log="$build/findings/$t.log"
  if "$build/tests/fuzz/$t" "$build/corpus/$t" "${keep_going[@]}" -max_total_time="$seconds" -timeout=30 \
    -rss_limit_mb=4096 -malloc_limit_mb=16384 -max_len=200000 -print_final_stats=1 \
    -artifact_prefix="$build/findings/$t/" >"$log" 2>&1; then
    echo "$t: no finding in ${seconds} s ($(grep -m1 -o 'stat::number_of_executed_units: [0-9]*' "$log" | grep -o '[0-9]*$') inputs, corpus $(ls "$build/corpus/$t" | wc -l))"
  else
    echo "$t: FINDING (see $log and $build/findings/$t/)"
    return 1
  fi
}
pids=()
names=()
for t in "${targets[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do sleep 1; done
  run "$t" &
  pids+=($!)
  names+=("$t")
done
for i in "${!pids[@]}"; do
  wait "${pids[$i]}" || status=1
done
exit $status
