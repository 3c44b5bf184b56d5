#!/usr/bin/env bash
# Install sartor's build dependencies (Debian 12 packages) when missing, then
# configure and build with CMake + Ninja.
#
# Usage: bash scripts/setup.sh [--tests | --no-tests] [--bench] [--sanitize] [--build-dir DIR]
#
#   --tests       build the GoogleTest suites too (the default: scripts/test.sh
#                 relies on it)
#   --no-tests    build only the libraries and the sartor program (the
#                 benchmarks live under tests/ and are skipped too)
#   --bench       also install python3-open3d (the Open3D baseline of
#                 `bench_scan --open3d`)
#   --sanitize    build into build-asan (not ./build) with -DSARTOR_SANITIZE=ON
#                 (AddressSanitizer + UBSan, RelWithDebInfo for usable traces;
#                 no benchmarks: timings under the sanitizers mean nothing)
#   --build-dir   build folder (default: build, or build-asan with --sanitize;
#                 also settable through SARTOR_BUILD_DIR)
#
# Packages are checked with dpkg-query; apt-get runs (as root, or through sudo)
# only when something is missing, so a second run goes straight to an
# incremental build. The build uses -j$(nproc).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

tests=ON
sanitize=OFF
bench=OFF
build_dir="${SARTOR_BUILD_DIR:-}"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --tests) tests=ON ;;
    --no-tests) tests=OFF ;;
    --sanitize) sanitize=ON ;;
    --bench) bench=ON ;;
    --build-dir) shift; build_dir="${1:?--build-dir needs a folder}" ;;
    --build-dir=*) build_dir="${1#--build-dir=}" ;;
    -h|--help) sed -n '2,20p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "setup.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
if [[ -z "$build_dir" ]]; then
  if [[ "$sanitize" == ON ]]; then build_dir=build-asan; else build_dir=build; fi
fi

# ---- dependencies ----------------------------------------------------------
packages=(
  cmake ninja-build g++
  libeigen3-dev libceres-dev libopenmesh-dev libdraco-dev libfmt-dev
  libsqlite3-dev libgtest-dev libcli11-dev nlohmann-json3-dev
  python3-ezdxf
)
if [[ "$bench" == ON ]]; then packages+=(python3-open3d); fi
missing=()
for p in "${packages[@]}"; do
  status="$(dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null || true)"
  [[ "$status" == installed ]] || missing+=("$p")
done
if [[ ${#missing[@]} -gt 0 ]]; then
  echo "setup.sh: installing missing packages: ${missing[*]}"
  sudo_cmd=()
  if [[ "$(id -u)" -ne 0 ]]; then
    if command -v sudo >/dev/null 2>&1; then
      sudo_cmd=(sudo)
    else
      echo "setup.sh: not root and no sudo; install as root: apt-get install ${missing[*]}" >&2
      exit 1
    fi
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -q
  "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# ---- configure and build ---------------------------------------------------
build_type=Release
sanitize_flags=()
if [[ "$sanitize" == ON ]]; then
  # -O1 with line tables only (-g1): the sanitizer build compiles in about half
  # the time of -O2 -g (the largest sources exceed GCC's variable-tracking
  # limit at -O2 -g), and reports still name file and line.
  build_type=RelWithDebInfo
  sanitize_flags=(-DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG")
fi

cache="$build_dir/CMakeCache.txt"
if [[ -f "$cache" ]] && ! grep -q '^CMAKE_GENERATOR:INTERNAL=Ninja$' "$cache"; then
  echo "setup.sh: $build_dir was configured with another generator; remove it and re-run" >&2
  exit 1
fi

jobs="$(nproc)"
# Re-running the configure step on an existing tree takes about a second and
# keeps the options in step with this script's flags.
cmake -S . -B "$build_dir" -G Ninja \
  -DCMAKE_BUILD_TYPE="$build_type" \
  -DSARTOR_BUILD_TESTS="$tests" \
  -DSARTOR_SANITIZE="$sanitize" "${sanitize_flags[@]}" \
  -DSARTOR_BUILD_BENCHMARKS="$([[ "$sanitize" == ON ]] && echo OFF || echo ON)" >/dev/null
cmake --build "$build_dir" -j"$jobs"
echo "setup.sh: built $build_dir ($build_type, tests $tests, sanitize $sanitize)"
