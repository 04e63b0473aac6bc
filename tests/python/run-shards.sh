#!/usr/bin/env bash
# make test-py: every Python test once, as concurrent pytest processes (from the repository root):
#   bash tests/python/run-shards.sh PYTHON LOGDIR [RT_SHARDS]
# The tests marked `realtime` (tests/conftest.py: on the wall clock, mostly waiting; about 10 % of a core each) are
# dealt round-robin into RT_SHARDS (default 3) processes that run beside the one process of all the others, so
# that their waiting overlaps the CPU-bound tests instead of adding to them. Each real-time test keeps its own
# check that its world kept real time (late periods). The shards' logs are printed after the main run; the exit
# status is non-zero if any process failed (pytest's own status: 5 if one collected nothing).
set -uo pipefail
py=$1
logdir=$2
n=${3:-3}
mkdir -p "$logdir"
rm -f "$logdir"/realtime-*.log

if ! listing=$("$py" -m pytest -q -p no:cacheprovider --collect-only -m realtime tests/python 2>&1); then
    echo "$listing"
    echo "run-shards: collecting the real-time tests failed (or none is marked realtime, tests/conftest.py)" >&2
    exit 2
fi
mapfile -t rt < <(grep '::' <<<"$listing")
[ "$n" -le "${#rt[@]}" ] || n=${#rt[@]}

pids=()
for ((s = 0; s < n; s++)); do
    ids=()
    for ((k = s; k < ${#rt[@]}; k += n)); do ids+=("${rt[k]}"); done
    "$py" -m pytest -q -p no:cacheprovider "${ids[@]}" >"$logdir/realtime-$s.log" 2>&1 &
    pids+=($!)
done

"$py" -m pytest -q -m "not realtime" tests/python
status=$?
echo "run-shards: the $((${#rt[@]})) real-time tests ran beside the others in $n processes:"
for ((s = 0; s < n; s++)); do
    wait "${pids[s]}"
    rc=$?
    echo "---- real-time shard $s (exit $rc; $logdir/realtime-$s.log)"
    cat "$logdir/realtime-$s.log"
    [ "$rc" -eq 0 ] || status=1
done
exit "$status"
