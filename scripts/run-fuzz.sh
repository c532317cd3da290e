#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/) with clang, AddressSanitizer and UBSan in
# ./build-sanitize/fuzzing, replays every saved regression input (fuzz/regressions/TARGET/), then runs
# each target for SECONDS (default 25) on a copy of its seed corpus (fuzz/corpus/TARGET/).
# Prints each target's executions; exits non-zero when a target crashed (the input that did
# it is kept in build-sanitize/fuzzing/crashes/).
#   scripts/run-fuzz.sh [SECONDS] [TARGET...]
#   scripts/run-fuzz.sh --ci [TARGET...]
# --ci (what .ci/run does): a fixed number of executions per target (CI_RUNS below, about
# 15-25 s each on the 2-core VMs) from a fresh copy of the seeds with libFuzzer seed 1, so
# that CI runs exactly the inputs a developer's run of the same command did, not new ones
# that happen to come up within a time limit.
set -euo pipefail
cd "$(dirname "$0")/.."
CI=0
if [ "${1:-}" = "--ci" ]; then CI=1; shift; SECONDS_EACH=600; else SECONDS_EACH=${1:-25}; shift || true; fi
declare -A CI_RUNS=([calibration]=40000 [stereo_calib_pair]=30000 [hand_model]=100000
                    [tracker_config]=100000 [robot_hand]=100000 [json_lines]=30000
                    [sequence_frame]=30000 [udp_target]=200000 [calibration_image]=30000)

TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(calibration stereo_calib_pair hand_model tracker_config
                                    robot_hand json_lines sequence_frame udp_target calibration_image)
scripts/sanitize-build.sh "${TARGETS[@]/#/fuzz_}"

mkdir -p build-sanitize/fuzzing/crashes build-sanitize/fuzzing/logs
failed=0
printf '%-20s %12s %8s  %s\n' target executions seconds result
for t in "${TARGETS[@]}"; do
  bin=build-sanitize/fuzz/fuzz_$t
  # Saved inputs that once crashed must not crash again.
  if compgen -G "fuzz/regressions/$t/*" > /dev/null; then
    if ! "$bin" fuzz/regressions/"$t"/* > build-sanitize/fuzzing/logs/$t.regressions.log 2>&1; then
      echo "$t: a regression input crashes again (build-sanitize/fuzzing/logs/$t.regressions.log)"
      failed=1
    fi
  fi
  work=build-sanitize/fuzzing/corpus/$t
  extra=()
  if [ $CI -eq 1 ]; then
    work=build-sanitize/fuzzing/ci-corpus/$t
    rm -rf "$work"
    extra=(-seed=1 -runs="${CI_RUNS[$t]}")
  fi
  mkdir -p "$work"
  cp -n fuzz/corpus/"$t"/* "$work"/ 2>/dev/null || true
  log=build-sanitize/fuzzing/logs/$t.log
  result=ok
  start=$(date +%s)
  "$bin" "$work" -max_total_time="$SECONDS_EACH" -max_len=65536 -timeout=10 -rss_limit_mb=2048 "${extra[@]}" \
    -artifact_prefix=build-sanitize/fuzzing/crashes/"$t"- -print_final_stats=1 > "$log" 2>&1 || { result="CRASH (see $log)"; failed=1; }
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
  printf '%-20s %12s %8s  %s\n' "$t" "$runs" "$(( $(date +%s) - start ))" "$result"
done
exit $failed
