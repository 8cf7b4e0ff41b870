#!/usr/bin/env bash
# Installs every Debian package itorl needs. Idempotent: silent when all is there.
# Debian's libtorch links the reference BLAS; libopenblas0-openmp makes its matrix
# products about 9x faster (≈6 → ≈55 GFLOP/s on one core for a 1024² product).
# libgloo-dev: the headers of c10d's Gloo process group (data-parallel ranks); its
# library is already inside Debian's libtorch. libblas-dev: the link-time name of the BLAS
# the attention kernel calls (the same libblas.so.3 torch runs on). libisal-dev: CRC-32C for
# TensorBoard's event files; python3-protobuf, protobuf-compiler and python3-crc32c: the
# independent reader that tests them (tests/tensorboard/). pybind11-dev, python3-dev,
# python3-numpy and python3-pytest: the Python module itorl (python/) and its tests.
# python3-torch: torchrun, torch's launcher (the libtorch itorl links), which the many-machine
# tests start ranks with.
set -euo pipefail

packages=(
  g++ cmake make pkg-config clang-format
  libtorch-dev libopenblas0-openmp libgloo-dev libblas-dev
  libbox2d-dev libode-dev libmujoco-dev libqhull-dev
  libcxxopts-dev nlohmann-json3-dev libeigen3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libhdf5-dev libcairo2-dev zlib1g-dev
  libisal-dev python3-protobuf protobuf-compiler python3-crc32c
  pybind11-dev python3-dev python3-numpy python3-pytest python3-torch
)
# A real browser for the report page's test (Report.HeadlessChromiumRendersTheRunAndStudyPages,
# skipped without it): when asked (tools/test.sh asks; the quickstart does not need it).
if [ "${ITORL_WITH_BROWSER:-0}" = 1 ]; then packages+=(chromium); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q '^install ok installed$'; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "itorl setup: installing ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
# One update per machine: apt's lists are empty on a fresh image.
if [ -z "$(ls -A /var/lib/apt/lists 2>/dev/null | grep -v -e lock -e partial)" ] ||
  ! apt-cache show "${missing[0]}" >/dev/null 2>&1; then
  "${sudo_cmd[@]}" apt-get update -qq
fi
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "itorl setup: done"
