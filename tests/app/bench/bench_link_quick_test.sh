#!/usr/bin/env bash
# scripts/bench-link --quick end to end (CTest BenchLink.QuickRunPrintsEveryMetric):
# it exits 0 and prints every metric line with numeric values, and leaves
# nothing of its run behind. Timings are never judged. Without image_view
# (ros-image-view) the run fails, and so does this test, with its message.
# VAP_BUILD_DIR: the build tree (set by CTest).
set -uo pipefail
root=$1
log=$(mktemp)
trap 'rm -f "$log"' EXIT
unset ROS_MASTER_URI
timeout 110 "$root/scripts/bench-link" --quick >"$log" 2>&1
status=$?
cat "$log"
fail() { echo "FAIL: $*"; exit 1; }
[[ $status -eq 0 ]] || fail "bench-link --quick exited $status"

num='[0-9]+([.][0-9]+)?'
expect() {  # NAME KEY...: a line `metric NAME ... KEY=<number> ...`
  local name=$1 key line
  shift
  line=$(grep -E "^metric $name( |$)" "$log" | tail -n 1)
  [[ -n $line ]] || fail "no 'metric $name' line"
  for key in "$@"; do
    [[ $line =~ [[:space:]]$key=$num([[:space:]]|$) ]] || fail "'metric $name' has no numeric $key=: $line"
  done
}
expect image_to_vision_ms p50 p99 max n
expect vision_processing_ms p50 p99 max n
expect joystick_to_twist_ms p50 p99 max n changes missed
expect camera_fps colour depth processed superseded
expect cpu_station_pct value sim
expect cpu_image_view_color_pct value xvfb sim
expect cpu_image_view_color_depth_pct value color depth xvfb sim
for name in image_to_vision_ms joystick_to_twist_ms; do
  grep -E "^metric $name " "$log" | tail -n 1 | grep -Eq ' n=[1-9][0-9]*' || fail "$name: no samples"
done

port=$(sed -n 's|.*private roscore at http://127.0.0.1:\([0-9]*\).*|\1|p' "$log" | head -n 1)
[[ -n $port ]] || fail "no private roscore reported"
sleep 1
if pgrep -f "roscore -p $port" >/dev/null || pgrep -f "__master:=http://127.0.0.1:$port" >/dev/null ||
  pgrep -f "__name:=bench_iv_" >/dev/null || pgrep -f "__name:=bench_station" >/dev/null; then
  fail "processes of the run are still alive"
fi
echo "PASS"
