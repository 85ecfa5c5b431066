#!/usr/bin/env bash
# Figures for the README's "Faults and limits": what a campaign does when a worker is stopped
# (SIGSTOP), when one is killed (SIGKILL), and when the disk fills - with the real binary, not
# a test double. Not a test (it takes a few minutes); prints what happened.
#   tests/figures/campaign_faults.sh [build/tools/pickbench]
# The full-disk part needs a private mount namespace (root, or unshare's user namespaces).
set -uo pipefail
bin=${1:-build/tools/pickbench}
work=$(mktemp -d /tmp/pickbench_faults.XXXXXX)
trap 'rm -rf "$work"' EXIT
cat > "$work/box.yaml" <<'EOF'
name: fast_box
placement: {mode: packed, margin: 0.06}
pick: {hold_time: 0.3}
objects:
  - {name: red_box, shape: box, size: [0.07, 0.055, 0.13], mass: 0.3, color: [0.8, 0.15, 0.12]}
target: red_box
EOF

outcomes() { python3 -c '
import json, sys, collections
c = collections.Counter(); msgs = {}
for line in open(sys.argv[1]):
    r = json.loads(line); c[r["outcome"]] += 1
    if r["outcome"] in ("timeout", "error"): msgs[r["outcome"]] = r["message"]
print("   outcomes:", dict(c))
for k, m in msgs.items(): print("   %s: %s" % (k, m))' "$1"; }

workers() { pgrep -P "$1" | sort -n; }

echo "== a worker stopped (SIGSTOP), another killed (SIGKILL): 8 trials, 2 workers, --trial-timeout 15"
"$bin" run "$work/box.yaml" --trials 8 --jobs 2 --trial-timeout 15 --out "$work/faults" > "$work/faults.log" 2>&1 &
run=$!
for _ in $(seq 200); do [ "$(workers $run | wc -l)" -ge 2 ] && break; sleep 0.1; done
sleep 2
mapfile -t w < <(workers $run)
t0=$(date +%s.%N)
kill -STOP "${w[0]}"; echo "   stopped worker ${w[0]}"
kill -KILL "${w[1]}"; echo "   killed worker ${w[1]}"
wait $run; rc=$?
echo "   run exit code $rc after $(python3 -c "print(round($(date +%s.%N) - $t0, 1))") s"
outcomes "$work/faults/trials.jsonl"
echo "== --resume runs the error trial again (not the timeout)"
"$bin" run "$work/box.yaml" --trials 8 --jobs 2 --trial-timeout 15 --out "$work/faults" --resume 2>&1 | tail -1
outcomes "$work/faults/trials.jsonl"

echo "== the disk fills: run into a 400 KiB tmpfs"
if unshare -m true 2>/dev/null; then
  mkdir -p "$work/full"
  unshare -m bash -c "mount -t tmpfs -o size=400k tmpfs '$work/full' && '$bin' run '$work/box.yaml' --trials 6 --jobs 2 \
    --out '$work/full/out'; echo \"   run exit code \$?\"; ls '$work/full/out'; \
    python3 -c \"import sys; n = sum(1 for _ in open('$work/full/out/trials.jsonl')); print('   whole records in trials.jsonl:', n)\"" 2>&1 |
    grep -v "^\[" | tail -6
else
  echo "   (no private mount namespace here: skipped)"
fi
