#!/usr/bin/env bash
# scripts/sim-stack end to end: a private roscore, the simulated robot and the
# headless station run for a few seconds, the station sees the link up and the
# objects, and everything the script started is gone afterwards.
set -uo pipefail
root=$1
build=$2
log=$(mktemp)
trap 'rm -f "$log"' EXIT
unset ROS_MASTER_URI
VAP_BUILD_DIR=$build timeout 120 "$root/scripts/sim-stack" --duration 6 >"$log" 2>&1
status=$?
cat "$log"
fail() { echo "FAIL: $*"; exit 1; }
[[ $status -eq 0 ]] || fail "sim-stack exited $status"
grep -q "private roscore at http://127.0.0.1:" "$log" || fail "no private roscore reported"
grep -q "^link UP" "$log" || fail "the station never saw the link up"
grep -Eq "objects [1-9][0-9]* \(colour\+depth\)" "$log" || fail "no objects detected with depth"
port=$(sed -n 's|.*private roscore at http://127.0.0.1:\([0-9]*\).*|\1|p' "$log" | head -1)
sleep 1
if pgrep -f "roscore -p $port" >/dev/null || pgrep -f "__master:=http://127.0.0.1:$port" >/dev/null; then
  fail "processes of the run are still alive"
fi
echo "PASS"
