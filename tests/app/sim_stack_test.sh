#!/usr/bin/env bash
# scripts/sim-stack end to end: a private roscore, the simulated robot and the
# station run for a few seconds, and everything the script started is gone
# afterwards. Mode `headless`: vap-station-cli sees the link up and the objects.
# Mode `window`: without a display vap-station is refused with a clear error;
# offscreen it saves a screenshot after 8 s, large enough (> 100 kB) to hold
# the camera image (the "no camera" screen compresses to far less).
set -uo pipefail
root=$1
build=$2
mode=$3
log=$(mktemp)
trap 'rm -f "$log"' EXIT
unset ROS_MASTER_URI
fail() { echo "FAIL: $*"; exit 1; }
if [[ $mode == headless ]]; then
  VAP_BUILD_DIR=$build timeout 120 "$root/scripts/sim-stack" --headless --duration 6 >"$log" 2>&1
  status=$?
  cat "$log"
  [[ $status -eq 0 ]] || fail "sim-stack exited $status"
  grep -q "^link UP" "$log" || fail "the station never saw the link up"
  grep -Eq "objects [1-9][0-9]* \(colour\+depth\)" "$log" || fail "no objects detected with depth"
else
  shot=$(mktemp --suffix=.png)
  trap 'rm -f "$log" "$shot"' EXIT
  # Without a display and without offscreen, the window cannot open: a clear error, exit 1.
  env -u DISPLAY -u WAYLAND_DISPLAY -u QT_QPA_PLATFORM VAP_BUILD_DIR=$build "$root/scripts/sim-stack" >"$log" 2>&1
  [[ $? -eq 1 ]] && grep -q "no display for the station's window" "$log" || { cat "$log"; fail "no clear no-display error"; }
  QT_QPA_PLATFORM=offscreen VAP_BUILD_DIR=$build timeout 120 "$root/scripts/sim-stack" \
    --station-arg --screenshot-after --station-arg 8 --station-arg "$shot" >"$log" 2>&1
  status=$?
  cat "$log"
  [[ $status -eq 0 ]] || fail "sim-stack exited $status"
  grep -q "vap-station: screenshot saved to $shot" "$log" || fail "no screenshot reported"
  [[ $(stat -c %s "$shot") -gt 100000 ]] || fail "the screenshot is too small to show the station"
fi
grep -q "private roscore at http://127.0.0.1:" "$log" || fail "no private roscore reported"
port=$(sed -n 's|.*private roscore at http://127.0.0.1:\([0-9]*\).*|\1|p' "$log" | head -1)
sleep 1
if pgrep -f "roscore -p $port" >/dev/null || pgrep -f "__master:=http://127.0.0.1:$port" >/dev/null; then
  fail "processes of the run are still alive"
fi
echo "PASS"
