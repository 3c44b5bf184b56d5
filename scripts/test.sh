#!/usr/bin/env bash
# Build sartor with its tests (scripts/setup.sh) and run them, in up to three
# stages:
#   normal  the Release build in ./build, every test (ctest)
#   asan    the AddressSanitizer + UBSan build in ./build-asan, every test but
#           those labelled "slow" (crash_test, big_scan_test: tests that take
#           too long under the sanitizers) and eight that repeat their suite's
#           code on more inputs (SARTOR_ASAN_EXCLUDE, a ctest -E regex; see
#           below); any sanitizer report fails the test it happens in
#   fuzz    scripts/fuzz.sh: every libFuzzer target for 30 s (SARTOR_FUZZ_SECONDS)
#
# Usage: bash scripts/test.sh [--stages LIST] [setup.sh options] [-- extra ctest arguments]
#   bash scripts/test.sh                       # all three stages (what CI runs)
#   bash scripts/test.sh --stages normal       # only the normal suite
#   bash scripts/test.sh --sanitize            # only the ASan/UBSan stage
#   bash scripts/test.sh --stages normal -- -LE install   # skip the install test
#   bash scripts/test.sh --stages normal -- -R Catalogue  # tests matching a regex
#
# Extra ctest arguments go to the ctest stages. Exits non-zero when any stage
# fails (the later stages still run); ctest prints its closing summary line
# ("100% tests passed, 0 tests failed out of N") for each ctest stage.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

setup_args=()
ctest_args=()
stages="normal,asan,fuzz"
build_dir="${SARTOR_BUILD_DIR:-}"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --) shift; ctest_args=("$@"); break ;;
    --no-tests) echo "test.sh: --no-tests makes no sense here" >&2; exit 2 ;;
    --stages) shift; stages="${1:?--stages needs a list: normal,asan,fuzz}" ;;
    --stages=*) stages="${1#--stages=}" ;;
    --sanitize) stages=asan ;;
    --build-dir) build_dir="${2:?--build-dir needs a folder}"; shift ;;
    --build-dir=*) build_dir="${1#--build-dir=}" ;;
    *) setup_args+=("$1") ;;
  esac
  shift
done
IFS=, read -r -a stage_list <<<"$stages"
for s in "${stage_list[@]}"; do
  case "$s" in normal|asan|fuzz) ;; *) echo "test.sh: unknown stage '$s'" >&2; exit 2 ;; esac
done

# The viewer test needs a real browser (and python3 to read its screenshot); it
# skips without them, so this is best effort and only for tests.
if ! command -v chromium >/dev/null 2>&1; then
  sudo_cmd=()
  [[ "$(id -u)" -eq 0 ]] || sudo_cmd=(sudo)
  if [[ "$(id -u)" -eq 0 ]] || command -v sudo >/dev/null 2>&1; then
    echo "test.sh: installing chromium for the viewer test"
    export DEBIAN_FRONTEND=noninteractive
    { "${sudo_cmd[@]}" apt-get update -q && \
      "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends chromium python3; } ||
      echo "test.sh: could not install chromium; the browser test will skip" >&2
  fi
fi

status=0
stage_time() { echo "test.sh: stage $1 took $(( $(date +%s) - $2 )) s"; }
for s in "${stage_list[@]}"; do
  t0=$(date +%s)
  case "$s" in
    normal)
      dir="${build_dir:-build}"
      bash scripts/setup.sh --tests --build-dir "$dir" "${setup_args[@]}"
      ctest --test-dir "$dir" --output-on-failure -j"$(nproc)" "${ctest_args[@]}" || status=1
      ;;
    asan)
      dir="${build_dir:-build-asan}"
      bash scripts/setup.sh --tests --sanitize --build-dir "$dir" "${setup_args[@]}"
      # Left out here, run in the normal stage: tests that only repeat, twenty
      # times slower, code the lighter tests of their suite run under the
      # sanitizers too (together 45% of this stage's time before):
      #   the two synthesis-accuracy tests (100 ANSUR subjects each);
      #   MakeGarment's retry-order, rebuild, clearance and hardest-bodice tests
      #   (the same make_garment as its other 19 tests, on more bodies);
      #   the report drawn in chromium (the report itself is built by the other
      #   Report tests; the browser is not sanitized);
      #   the immutable database (the same commands as the mode-0444 one: only
      #   the kernel's reason for refusing a write differs).
      # The 50-body mesh and measure shards check every third body here.
      asan_exclude="${SARTOR_ASAN_EXCLUDE:-SynthesizeBody\.hits_ansur_targets|MakeGarment\.(retries_built_ahead|a_piece_left_over_a_limit|cloth_stays_outside_the_body|the_benchmarks_hardest_bodices)|Report\.chromium_draws|DbBadInput\.an_immutable_database}"
      # halt_on_error: a UBSan report ends the test as a failure instead of a
      # line in its log. Leak checking stays on.
      SARTOR_TEST_BODY_STRIDE="${SARTOR_TEST_BODY_STRIDE:-3}" \
      ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1}" \
      UBSAN_OPTIONS="${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}" \
        ctest --test-dir "$dir" --output-on-failure -j"$(nproc)" -LE slow -E "$asan_exclude" \
        "${ctest_args[@]}" || status=1
      ;;
    fuzz)
      bash scripts/fuzz.sh || status=1
      ;;
  esac
  stage_time "$s" "$t0"
done
exit "$status"
