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
echo "ok: two ranks give one process's estimates; shares follow the ranks' speeds"
