#!/usr/bin/env bash
# Build the libFuzzer targets (tests/fuzz) with clang and run each one for a
# bounded time from the committed seed corpus. Fails on any crash, sanitizer
# report (ASan, UBSan, LeakSanitizer), timeout or out-of-memory.
#
# Usage: bash scripts/fuzz.sh [--time SECONDS] [--build-dir DIR] [--no-build] [TARGET...]
#   --time        seconds per target (default 30, or SARTOR_FUZZ_SECONDS)
#   --build-dir   clang build folder (default build-fuzz)
#   --no-build    run the targets already built there
#   (the targets run one per core at a time, SARTOR_JOBS to change it)
#   (SARTOR_FUZZ_WITH_TESTS=ON also configures the test suites in that folder,
#   to build them with clang's ASan + UBSan too)
#   TARGET        fuzz_ply fuzz_obj fuzz_stl fuzz_xyz fuzz_csv fuzz_drc fuzz_glb
#                 fuzz_measurements fuzz_model (default: all)
#
# Needs clang++-14 and its libFuzzer runtime (Debian: clang-14, libclang-rt-14-dev;
# installed when missing, like scripts/setup.sh does). The corpus a run grows is
# kept in BUILD_DIR/corpus/<target> (the committed seeds stay as they are); a
# crashing input is saved in BUILD_DIR/findings/ and the script exits 1.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

seconds="${SARTOR_FUZZ_SECONDS:-30}"
build_dir=build-fuzz
build=1
targets=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --time) shift; seconds="${1:?--time needs seconds}" ;;
    --time=*) seconds="${1#--time=}" ;;
    --build-dir) shift; build_dir="${1:?--build-dir needs a folder}" ;;
    --build-dir=*) build_dir="${1#--build-dir=}" ;;
    --no-build) build=0 ;;
    -h|--help) sed -n '2,18p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "fuzz.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
    *) targets+=("$1") ;;
  esac
  shift
done
all=(fuzz_ply fuzz_obj fuzz_stl fuzz_xyz fuzz_csv fuzz_drc fuzz_glb fuzz_measurements fuzz_model)
[[ ${#targets[@]} -gt 0 ]] || targets=("${all[@]}")

# ---- the compiler ----------------------------------------------------------
if [[ "$build" == 1 ]]; then
need=()
command -v clang++-14 >/dev/null 2>&1 || need+=(clang-14)
ls /usr/lib/llvm-14/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1 ||
  need+=(libclang-rt-14-dev)
if [[ ${#need[@]} -gt 0 ]]; then
  echo "fuzz.sh: installing ${need[*]}"
  sudo_cmd=()
  [[ "$(id -u)" -eq 0 ]] || sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -q
  "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${need[@]}"
fi

# ---- build -----------------------------------------------------------------
launcher=()
command -v ccache >/dev/null 2>&1 && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSARTOR_BUILD_FUZZERS=ON \
  -DSARTOR_BUILD_TESTS="${SARTOR_FUZZ_WITH_TESTS:-OFF}" -DSARTOR_BUILD_BENCHMARKS=OFF \
  "${launcher[@]}" >/dev/null
cmake --build "$build_dir" -j"${SARTOR_JOBS:-$(nproc)}" --target "${targets[@]}"
fi

# ---- run -------------------------------------------------------------------
# The scratch files each input is written to live in memory where possible.
[[ -d /dev/shm && -w /dev/shm ]] && export TMPDIR=/dev/shm
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:allocator_may_return_null=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
mkdir -p "$build_dir/findings"
# One target per core at a time (SARTOR_JOBS to change it); each prints its
# summary when it ends, and its exit status is kept in findings/<target>.status.
jobs_max="${SARTOR_JOBS:-$(nproc)}"
run_target() {
  local t="$1"
  local seeds="tests/fuzz/corpus/${t#fuzz_}"
  local work="$build_dir/corpus/$t"
  local log="$build_dir/findings/$t.log"
  mkdir -p "$work"
  # -timeout: one input taking 10 s is a hang; -rss_limit_mb: 2 GB is a blow-up.
  if "$build_dir/tests/fuzz/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
      -max_len=65536 -print_final_stats=1 -artifact_prefix="$build_dir/findings/$t-" \
      "$work" "$seeds" >"$log" 2>&1; then
    echo "fuzz.sh: $t ran ${seconds}s: $(grep -E '^stat::number_of_executed_units|^stat::peak_rss_mb' "$log" | tr '\n' ' ')"
    echo 0 >"$build_dir/findings/$t.status"
  else
    { echo "fuzz.sh: $t FAILED; the log is $log, the input in $build_dir/findings/"
      grep -E 'ERROR|runtime error|finding|SUMMARY|Test unit written' "$log" | head -8 || true; } >&2
    echo 1 >"$build_dir/findings/$t.status"
  fi
}
for t in "${targets[@]}"; do
  rm -f "$build_dir/findings/$t.status"
  while [[ $(jobs -rp | wc -l) -ge $jobs_max ]]; do wait -n || true; done
  echo "fuzz.sh: $t for ${seconds}s (seeds tests/fuzz/corpus/${t#fuzz_})"
  run_target "$t" &
done
wait
failed=()
for t in "${targets[@]}"; do
  [[ "$(cat "$build_dir/findings/$t.status" 2>/dev/null)" == 0 ]] || failed+=("$t")
done
if [[ ${#failed[@]} -gt 0 ]]; then
  echo "fuzz.sh: ${#failed[@]} of ${#targets[@]} targets failed: ${failed[*]}" >&2
  exit 1
fi
echo "fuzz.sh: ${#targets[@]} targets ran ${seconds}s each (${jobs_max} at a time) without a finding"
