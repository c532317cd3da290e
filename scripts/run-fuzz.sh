#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/) with clang, AddressSanitizer and UBSan in
# ./build-fuzz, replays every saved regression input (fuzz/regressions/TARGET/), then runs
# each target for SECONDS (default 25) on a copy of its seed corpus (fuzz/corpus/TARGET/).
# Prints each target's executions; exits non-zero when a target crashed (the input that did
# it is kept in build-fuzz/crashes/).
#   scripts/run-fuzz.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH=${1:-25}
shift || true

for p in clang libclang-rt-14-dev; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends clang libclang-rt-14-dev
    break
  fi
done
scripts/setup.sh > /dev/null  # the other build dependencies

TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(calibration stereo_calib_pair hand_model tracker_config
                                    robot_hand json_lines sequence_frame udp_target)
cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DHANDTRACK_FUZZ=ON \
  -DHANDTRACK_SANITIZE=address,undefined -DHANDTRACK_BUILD_TESTS=OFF \
  -DHANDTRACK_BUILD_BENCHMARKS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" > build-fuzz-configure.log 2>&1 \
  || { cat build-fuzz-configure.log; exit 1; }
cmake --build build-fuzz -j "$(nproc)" --target "${TARGETS[@]/#/fuzz_}"

mkdir -p build-fuzz/crashes build-fuzz/logs
failed=0
printf '%-20s %12s %8s  %s\n' target executions seconds result
for t in "${TARGETS[@]}"; do
  bin=build-fuzz/fuzz/fuzz_$t
  # Saved inputs that once crashed must not crash again.
  if compgen -G "fuzz/regressions/$t/*" > /dev/null; then
    if ! "$bin" fuzz/regressions/"$t"/* > build-fuzz/logs/$t.regressions.log 2>&1; then
      echo "$t: a regression input crashes again (build-fuzz/logs/$t.regressions.log)"
      failed=1
    fi
  fi
  work=build-fuzz/corpus/$t
  mkdir -p "$work"
  cp -n fuzz/corpus/"$t"/* "$work"/ 2>/dev/null || true
  log=build-fuzz/logs/$t.log
  result=ok
  "$bin" "$work" -max_total_time="$SECONDS_EACH" -max_len=65536 -timeout=10 -rss_limit_mb=2048 \
    -artifact_prefix=build-fuzz/crashes/"$t"- -print_final_stats=1 > "$log" 2>&1 || { result="CRASH (see $log)"; failed=1; }
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
  printf '%-20s %12s %8s  %s\n' "$t" "$runs" "$SECONDS_EACH" "$result"
done
exit $failed
