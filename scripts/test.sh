#!/usr/bin/env bash
# Build sartor with its tests (scripts/setup.sh) and run every test with CTest.
#
# Usage: bash scripts/test.sh [setup.sh options] [-- extra ctest arguments]
#   bash scripts/test.sh                       # everything, in ./build
#   bash scripts/test.sh --sanitize            # the ASan/UBSan build in build-asan
#   bash scripts/test.sh -- -LE install        # skip the install/consumer test
#   bash scripts/test.sh -- -R Catalogue       # only tests matching a regex
#
# Exits with ctest's status; ctest prints its closing summary line
# ("100% tests passed, 0 tests failed out of N") either way.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

setup_args=()
ctest_args=()
build_dir="${SARTOR_BUILD_DIR:-build}"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --) shift; ctest_args=("$@"); break ;;
    --no-tests) echo "test.sh: --no-tests makes no sense here" >&2; exit 2 ;;
    --sanitize) setup_args+=("$1"); [[ -n "${SARTOR_BUILD_DIR:-}" ]] || build_dir=build-asan ;;
    --build-dir) setup_args+=("$1" "${2:?--build-dir needs a folder}"); build_dir="$2"; shift ;;
    --build-dir=*) setup_args+=("$1"); build_dir="${1#--build-dir=}" ;;
    *) setup_args+=("$1") ;;
  esac
  shift
done

bash scripts/setup.sh --tests --build-dir "$build_dir" "${setup_args[@]}"
exec ctest --test-dir "$build_dir" --output-on-failure -j"$(nproc)" "${ctest_args[@]}"
