#!/usr/bin/env bash
# MPI rating (issue 13): `mpirun -np 2 handtrack track` writes the same estimates as one
# process with the same seed, and says it rated on two ranks; ranks of unequal speed get
# unequal shares. Usage: mpi_two_ranks.sh HANDTRACK MPIEXEC
set -euo pipefail
bin=$1
mpiexec=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$bin" synth --out "$dir/seq" --frames 12 --seed 2 --background clutter --noise 3 2>/dev/null
"$bin" track --sequence "$dir/seq" --backend cpu --particles 600 --out "$dir/one.jsonl" --no-progress 2>"$dir/one.log"
# As root, Open MPI wants --allow-run-as-root; two ranks on a two-core box, --oversubscribe.
flags=(--oversubscribe)
[ "$(id -u)" -eq 0 ] && flags+=(--allow-run-as-root)
# In a sanitizer build, LeakSanitizer is off for the ranks alone: Open MPI leaves its
# plugins' allocations at MPI_Finalize, in libraries already unloaded (no suppression can
# name them). Address and UB checks stay on.
ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0" \
  "$mpiexec" "${flags[@]}" -np 2 "$bin" track --sequence "$dir/seq" --backend cpu --particles 600 \
    --out "$dir/two.jsonl" --no-progress 2>"$dir/two.log" || { echo "FAIL: mpirun:"; cat "$dir/two.log"; exit 1; }
grep -q "on mpi: 2 ranks" "$dir/two.log" || { echo "FAIL: the run does not say it rated on 2 ranks:"; cat "$dir/two.log"; exit 1; }
[ "$(wc -l < "$dir/one.jsonl")" -eq 12 ] || { echo "FAIL: one process wrote $(wc -l < "$dir/one.jsonl") lines"; exit 1; }
# The same estimates, within 1e-6 (the ratings are integer sums: in practice identical).
python3 - "$dir/one.jsonl" "$dir/two.jsonl" <<'PY'
import json, sys
a = [json.loads(l) for l in open(sys.argv[1])]
b = [json.loads(l) for l in open(sys.argv[2])]
assert len(a) == len(b), (len(a), len(b))
worst = 0.0
for x, y in zip(a, b):
    assert x["valid"] == y["valid"], x["frame"]
    for k, v in x["state"].items():
        worst = max(worst, abs(v - y["state"][k]))
print("largest state difference", worst)
sys.exit(0 if worst <= 1e-6 else 1)
PY
# A longer clip, for the shape fit and the faults: the 12 frames three times over (rendering
# more is slow under the sanitizers).
mkdir -p "$dir/long/left" "$dir/long/right"
cp "$dir/seq/calib.yml" "$dir/long/"
for k in $(seq 0 35); do
  for v in left right; do cp "$dir/seq/$v/$(printf %06d $((k % 12))).png" "$dir/long/$v/$(printf %06d "$k").png"; done
done
# The shape fit sets a new hand model on the backend (RatingBackend::setModel): rank 0
# sends it to the other ranks. Begun after ten frames fitted well and frozen after six
# (where each factor's evidence peaks), the fit moves its factors; the checks that withhold
# frames are off, because the fit waits for frames called valid and 600 particles track this
# clip roughly. The estimates, and the shape, are still one process's.
printf '%%YAML:1.0\n---\ninit:\n  min_edge: 0\n  max_depth_gap_mm: 0\n  size_check_frames: 0\nshape:\n  fit: 1\n  frames: 6\n' > "$dir/moving.yml"
"$bin" track --sequence "$dir/long" --backend cpu --particles 600 --config "$dir/moving.yml" \
  --out "$dir/shape_one.jsonl" --no-progress 2>/dev/null
ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0" \
  "$mpiexec" "${flags[@]}" -np 2 "$bin" track --sequence "$dir/long" --backend cpu --particles 600 \
    --config "$dir/moving.yml" --out "$dir/shape_two.jsonl" --no-progress 2>"$dir/shape_two.log" ||
  { echo "FAIL: mpirun (shape fit):"; cat "$dir/shape_two.log"; exit 1; }
cmp "$dir/shape_one.jsonl" "$dir/shape_two.jsonl" || { echo "FAIL: the shape fit's estimates differ across ranks"; exit 1; }
python3 - "$dir/shape_one.jsonl" <<'PY' || { echo "FAIL: the shape never moved"; exit 1; }
import json, sys
h = [json.loads(l)["hand"] for l in open(sys.argv[1])][-1]
shape = tuple(h[k] for k in ("finger_length", "palm_width", "palm_length", "thumb_length"))
print("shape at the end", shape)
sys.exit(0 if shape != (1.0, 1.0, 1.0, 1.0) else 1)
PY
# Ranks of unequal speed (MPMD: rank 1 rates with the single-threaded per-pixel reference,
# several times slower than the row masks): the shares follow the measured speeds, and the
# estimates are still one process's.
ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0" \
  "$mpiexec" "${flags[@]}" -np 1 "$bin" track --sequence "$dir/seq" --backend cpu --particles 600 \
    --out "$dir/mixed.jsonl" --no-progress : -np 1 "$bin" track --sequence "$dir/seq" --backend reference \
    --particles 600 --out "$dir/unused.jsonl" --no-progress 2>"$dir/mixed.log" || { echo "FAIL: mpirun (mixed):"; cat "$dir/mixed.log"; exit 1; }
cmp "$dir/one.jsonl" "$dir/mixed.jsonl" || { echo "FAIL: the mixed ranks' estimates differ"; exit 1; }
[ ! -e "$dir/unused.jsonl" ] || { echo "FAIL: rank 1 wrote an output"; exit 1; }
share=$(grep -o "rank 1 [^;)]*cpu-reference, [0-9.]* %" "$dir/mixed.log" | grep -o "[0-9.]* %$" | tr -d ' %')
[ -n "$share" ] || { echo "FAIL: no share of rank 1 in:"; cat "$dir/mixed.log"; exit 1; }
python3 -c "import sys; s = float('$share'); print('share of the slower rank', s, '%'); sys.exit(0 if s < 35 else 1)" ||
  { echo "FAIL: the slower rank's share did not fall"; cat "$dir/mixed.log"; exit 1; }
# Faults. The pid of rank 1 of the run writing OUT.
rank1() {
  for p in $(pgrep -f -- "--out $1"); do
    tr '\0' '\n' < "/proc/$p/environ" 2>/dev/null | grep -qx 'OMPI_COMM_WORLD_RANK=1' && echo "$p"
  done
}
"$bin" track --sequence "$dir/long" --backend cpu --particles 600 --out "$dir/long.jsonl" --no-progress 2>/dev/null
# Starts a 2-rank run into OUT in the background (bounded: a hang fails the test) and waits
# for its third line.
start_run() {
  ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0" \
    timeout 300 "$mpiexec" "${flags[@]}" -np 2 "$bin" track --sequence "$dir/long" --backend cpu --particles 600 \
      --out "$1" --no-progress --mpi-timeout 2 2>"$1.log" &
  run_pid=$!
  for _ in $(seq 1 300); do
    [ -e "$1" ] && [ "$(wc -l < "$1")" -ge 3 ] && return 0
    sleep 0.05
  done
  echo "FAIL: the run did not reach its third frame"; cat "$1.log"; exit 1
}
# A rank that stops answering (SIGSTOP): rank 0 names it, rates alone, writes every frame
# with the one-process estimates, and the run exits 0.
# The pid of rank 1 of the run writing OUT, or a failure.
rank1_or_fail() {
  local p
  p=$(rank1 "$1")
  [ -n "$p" ] || { echo "FAIL: no rank 1 found (the run ended before the fault?)"; cat "$1.log"; exit 1; }
  echo "$p"
}
start_run "$dir/stalled.jsonl"
pid=$(rank1_or_fail "$dir/stalled.jsonl")
kill -STOP "$pid"
rc=0; wait "$run_pid" || rc=$?
[ "$rc" -eq 0 ] || { echo "FAIL: the stalled run exited $rc"; cat "$dir/stalled.jsonl.log"; exit 1; }
grep -Eq "MPI rank 1 \(.*\) did not (answer|take the request) within 2 s" "$dir/stalled.jsonl.log" ||
  { echo "FAIL: the silent rank is not named:"; cat "$dir/stalled.jsonl.log"; exit 1; }
cmp "$dir/long.jsonl" "$dir/stalled.jsonl" || { echo "FAIL: rating alone changed the estimates"; exit 1; }
# A rank that dies (SIGKILL): mpirun names it and ends the run; the lines written are whole
# and are the one-process run's first lines.
start_run "$dir/killed.jsonl"
pid=$(rank1_or_fail "$dir/killed.jsonl")
kill -KILL "$pid"
rc=0; wait "$run_pid" || rc=$?
[ "$rc" -ne 0 ] || { echo "FAIL: a killed rank gave exit 0"; exit 1; }
[ "$rc" -ne 124 ] || { echo "FAIL: the run with a killed rank hung"; cat "$dir/killed.jsonl.log"; exit 1; }
grep -q "rank 1 .*exited on signal 9" "$dir/killed.jsonl.log" || { echo "FAIL: the dead rank is not named:"; cat "$dir/killed.jsonl.log"; exit 1; }
n=$(wc -l < "$dir/killed.jsonl")
head -n "$n" "$dir/long.jsonl" | cmp - "$dir/killed.jsonl" || { echo "FAIL: the lines written before the kill are not whole"; exit 1; }
echo "ok: two ranks give one process's estimates; shares follow the ranks' speeds; a silent rank is named and" \
  "rank 0 finishes alone ($(wc -l < "$dir/stalled.jsonl") frames); a dead rank ends the run with $n whole lines"
