# Sourced by the plugin tests: installs itorl from BUILD_DIR into a temporary prefix and builds an
# example plugin against it with find_package(itorl).
# After `plugin_setup SOURCE_DIR BUILD_DIR EXAMPLE LIBRARY`: $tmp (removed on exit), $itorl (the
# installed executable) and $plugin (the built library).
set -euo pipefail

fail() { echo "FAIL: $*" >&2; exit 1; }

plugin_setup() {
  local src=$1 build=$2 example=$3 library=$4
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
  cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
  [ -f "$tmp/prefix/include/itorl/models/registry.h" ] || fail "headers not installed"
  [ -f "$tmp/prefix/include/itorl/envs/registry.h" ] || fail "envs/registry.h not installed"
  [ -f "$tmp/prefix/lib/cmake/itorl/itorlConfig.cmake" ] || fail "CMake package not installed"
  cmake -S "$src/examples/$example" -B "$tmp/plugin" -DCMAKE_PREFIX_PATH="$tmp/prefix" \
    >"$tmp/configure.log" 2>&1 || { cat "$tmp/configure.log"; fail "plugin configure"; }
  cmake --build "$tmp/plugin" -j2 >"$tmp/build.log" 2>&1 ||
    { cat "$tmp/build.log"; fail "plugin build"; }
  plugin="$tmp/plugin/$library"
  [ -f "$plugin" ] || fail "no $plugin"
  itorl="$tmp/prefix/bin/itorl"
}
