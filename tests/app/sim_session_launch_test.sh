#!/usr/bin/env bash
# resources/launch/sim_session.launch through roslaunch: the simulator and the
# headless station start from the build's ROS package, the station sees the
# link up, and roslaunch ends when the station's duration is over.
set -uo pipefail
root=$1
build=$2
export PATH=/usr/bin:$PATH
port=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
unset ROS_HOSTNAME ROS_IPV6
export ROS_MASTER_URI=http://127.0.0.1:$port ROS_IP=127.0.0.1 ROS_PACKAGE_PATH=$build/ros
tmp=$(mktemp -d)
log=$tmp/roslaunch.log
export ROS_LOG_DIR=$tmp/ros-logs
# roscore's own children run in sessions of their own: SIGINT (not ignored, as
# it would be in a background command) lets roscore stop them.
setsid env --default-signal=INT roscore -p "$port" >"$tmp/roscore.log" 2>&1 &
master=$!
trap 'kill -INT "$master" 2>/dev/null; for _ in $(seq 50); do kill -0 "$master" 2>/dev/null || break; sleep 0.1; done
      kill -KILL -- "-$master" 2>/dev/null; rm -rf "$tmp"' EXIT
for _ in $(seq 100); do timeout 5 rostopic list >/dev/null 2>&1 && break; sleep 0.2; done
timeout 90 roslaunch "$root/resources/launch/sim_session.launch" duration:=5 seed:=2 >"$log" 2>&1
status=$?
cat "$log"
[[ $status -eq 0 ]] || { echo "FAIL: roslaunch exited $status"; exit 1; }
grep -q "^link UP" "$log" || { echo "FAIL: the station never saw the link up"; exit 1; }
grep -q "vap-sim-robot: profile (none: ideal), uncluttered scene, seed 2" "$log" || { echo "FAIL: the seed argument did not reach the simulator"; exit 1; }
echo PASS
