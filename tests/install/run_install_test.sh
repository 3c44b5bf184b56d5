#!/usr/bin/env bash
# Install a built sartor into a temporary prefix and build and run a consumer
# project against it (find_package(sartor) + sartor::modeling).
#
# Usage: run_install_test.sh BUILD_DIR CONSUMER_SOURCE_DIR [extra cmake args for the consumer...]
set -euo pipefail

build_dir="${1:?usage: run_install_test.sh BUILD_DIR CONSUMER_SOURCE_DIR [cmake args...]}"
consumer_src="${2:?usage: run_install_test.sh BUILD_DIR CONSUMER_SOURCE_DIR [cmake args...]}"
shift 2

cmake="${CMAKE:-cmake}"
work="$(mktemp -d "${TMPDIR:-/tmp}/sartor-install-test.XXXXXX")"
trap 'rm -rf "$work"' EXIT

echo "== install $build_dir into $work/prefix"
"$cmake" --install "$build_dir" --prefix "$work/prefix" >"$work/install.log" || {
  cat "$work/install.log"; exit 1; }
# Libraries and the package files sit under the configured libdir (lib, or
# lib/<multiarch> for a /usr prefix).
for f in libsartor_modeling.a sartorConfig.cmake sartorConfigVersion.cmake sartorTargets.cmake; do
  [[ -n "$(find "$work/prefix" -name "$f" -print -quit)" ]] || { echo "missing after install: $f"; exit 1; }
done
[[ -f "$work/prefix/include/sartor/modeling/core/catalogue.h" ]] || {
  echo "missing after install: include/sartor/modeling/core/catalogue.h"; exit 1; }

echo "== configure the consumer"
"$cmake" -S "$consumer_src" -B "$work/build" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF "$@"
# A stray sartor installed elsewhere (e.g. /usr/local) must not be what was found.
sartor_dir="$(sed -n 's/^sartor_DIR:PATH=//p' "$work/build/CMakeCache.txt")"
[[ "$sartor_dir" == "$work/prefix/"* ]] || { echo "found sartor at '$sartor_dir', not in the test prefix"; exit 1; }
echo "== build the consumer"
"$cmake" --build "$work/build"
echo "== run the consumer"
"$work/build/consumer"
