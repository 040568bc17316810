#!/usr/bin/env bash
# scripts/sim-stack end to end; usage: sim_stack_test.sh ROOT BUILD MODE.
#   headless: a private master, the simulated robot and vap-station-cli run for
#     a few seconds: the link comes up, objects are seen, the logs went to a new
#     folder of mode 700, and nothing the script started outlives it.
#   window: without a display vap-station is refused with a clear error;
#     offscreen it saves a screenshot after 8 s, large enough (> 100 kB) to
#     hold the camera image (the "no camera" screen compresses to far less).
#   external: with a master the test started (standing in for a robot's) in
#     ROS_MASTER_URI, the script starts no simulator, neither as a process nor
#     on that master, and says so; with --sim it starts one there.
#   loopback: with the private master, every listening socket of every process
#     the script started is on 127.0.0.1 (ss -ltunp), although ROS_HOSTNAME
#     names the machine.
#   signals: SIGTERM, then SIGINT, to the script while the station runs: it
#     exits 143 (130) within 5 s, and everything it started is gone by then;
#     also when the station ignores both signals (a stand-in that does).
#   task: --cluttered gives the window station the cluttered task, not when
#     the caller names a task, and not the headless core, and the simulator
#     the cluttered scene profile (else the uncluttered one) (stand-ins that
#     print their arguments).
set -uo pipefail
root=$1
build=$2
mode=$3
export PATH=/usr/bin:$PATH VAP_BUILD_DIR=$build
unset ROS_MASTER_URI ROS_HOSTNAME ROS_IP ROS_IPV6
tmp=$(mktemp -d)
# The mark of every process a run of the script starts (launch gives it to the
# script only; they inherit it).
mark=SIM_STACK_TEST_RUN=$tmp
marked() { grep -lsxz "$mark" /proc/[0-9]*/environ | cut -d/ -f3; }
test_master=
on_exit() {
  # After a failed check: what is left of the runs, and only that.
  local pid
  for pid in $(marked); do kill -KILL "$pid" 2>/dev/null; done
  [[ -n $test_master ]] && kill -KILL -- "-$test_master" 2>/dev/null
  sed -n 's|^sim-stack: logs in \(.*/vap-sim-stack\.[[:alnum:]]\{6\}\)$|\1|p' "$tmp"/*.log 2>/dev/null | xargs -r rm -rf
  rm -rf "$tmp"
}
trap on_exit EXIT
fail() { echo "FAIL: $*"; exit 1; }

free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

# The script in the background, as a supervisor would start it: SIGINT not
# ignored (bash makes background commands ignore it), output into $tmp/$1.log.
launch() {
  local name=$1
  shift
  env --default-signal=INT "$mark" "$root/scripts/sim-stack" "$@" >"$tmp/$name.log" 2>&1 &
  script_pid=$!
}

# Waits up to $3 s for a line matching $2 in log $1.
wait_for_line() {
  local deadline=$((SECONDS + $3))
  until grep -Eq "$2" "$tmp/$1.log"; do
    ((SECONDS < deadline)) || return 1
    sleep 0.2
  done
}

# The processes the script $1 started, and theirs, and so on.
descendants() {
  local child
  for child in $(pgrep -P "$1"); do
    echo "$child"
    descendants "$child"
  done
}
names_of() { [[ $# -eq 0 ]] || ps -o comm= -p "$(IFS=,; echo "$*")" | sort -u; }
gone() {
  local pid state
  for pid; do
    state=$(ps -o stat= -p "$pid" 2>/dev/null) || continue
    [[ $state == Z* ]] || return 1
  done
}

# The nodes registered on the master ROS_MASTER_URI names (what rosnode list
# prints, asked of the master directly because rosnode starts slowly).
nodes() {
  python3 -c 'import rosgraph
state = rosgraph.Master("/sim_stack_test").getSystemState()
print("\n".join(sorted({n for group in state for _, names in group for n in names})))'
}

# Checks that run $1 said it started a private master on loopback and that
# its logs went to a new private folder.
check_private_master() {
  local log=$tmp/$1.log logs
  grep -q "private ROS master at http://127.0.0.1:[0-9]* (loopback only); starting the simulator" "$log" ||
    fail "no private master reported"
  logs=$(sed -n 's/^sim-stack: logs in //p' "$log")
  [[ -d $logs && $(stat -c %a "$logs") == 700 && -s $logs/master.log ]] ||
    fail "the logs folder '$logs' is not a private folder (mode 700) holding the master's log"
}

# Nothing that a run started outlives it (zombies waiting for init aside).
no_survivors() {
  sleep 1
  local left
  mapfile -t left < <(marked)
  gone "${left[@]}" || fail "processes of the runs are still alive: $(names_of "${left[@]}")"
}

case $mode in
headless)
  launch run --headless --duration 6
  wait "$script_pid"
  status=$?
  cat "$tmp/run.log"
  [[ $status -eq 0 ]] || fail "sim-stack exited $status"
  grep -q "^link UP" "$tmp/run.log" || fail "the station never saw the link up"
  grep -Eq "objects [1-9][0-9]* \(colour\+depth\)" "$tmp/run.log" || fail "no objects detected with depth"
  check_private_master run
  no_survivors
  ;;
window)
  # Without a display and without offscreen, the window cannot open: a clear error, exit 1.
  env -u DISPLAY -u WAYLAND_DISPLAY -u QT_QPA_PLATFORM "$root/scripts/sim-stack" >"$tmp/nodisplay.log" 2>&1
  status=$?
  if [[ $status -ne 1 ]] || ! grep -q "no display for the station's window" "$tmp/nodisplay.log"; then
    cat "$tmp/nodisplay.log"
    fail "no clear no-display error (exit $status)"
  fi
  shot=$tmp/shot.png
  QT_QPA_PLATFORM=offscreen launch run --station-arg --screenshot-after --station-arg 8 --station-arg "$shot"
  wait "$script_pid"
  status=$?
  cat "$tmp/run.log"
  [[ $status -eq 0 ]] || fail "sim-stack exited $status"
  grep -q "vap-station: screenshot saved to $shot" "$tmp/run.log" || fail "no screenshot reported"
  [[ $(stat -c %s "$shot") -gt 100000 ]] || fail "the screenshot is too small to show the station"
  check_private_master run
  no_survivors
  ;;
external)
  port=$(free_port)
  export ROS_MASTER_URI=http://127.0.0.1:$port ROS_IP=127.0.0.1
  setsid rosmaster --core -p "$port" >"$tmp/master.log" 2>&1 &
  test_master=$!
  for _ in $(seq 100); do nodes >/dev/null 2>&1 && break; sleep 0.2; done
  nodes >/dev/null || fail "the test's master did not come up"

  launch nosim --headless --duration 6
  seen_station=false
  while kill -0 "$script_pid" 2>/dev/null; do
    registered=$(nodes 2>/dev/null)
    grep -qx /vap_station <<<"$registered" && seen_station=true
    grep -qx /vap_sim_robot <<<"$registered" && { cat "$tmp/nosim.log"; fail "a simulator registered on the external master"; }
    mapfile -t pids < <(descendants "$script_pid")
    names_of "${pids[@]}" | grep -qx vap-sim-robot && fail "sim-stack started vap-sim-robot"
    sleep 0.5
  done
  wait "$script_pid"
  status=$?
  cat "$tmp/nosim.log"
  [[ $status -eq 0 ]] || fail "sim-stack exited $status"
  $seen_station || fail "the station never registered on the external master"
  grep -q "using the ROS master at $ROS_MASTER_URI; not starting the simulator (pass --sim to start it there)" "$tmp/nosim.log" ||
    fail "sim-stack did not say it uses the master and starts no simulator"
  grep -q "private ROS master" "$tmp/nosim.log" && fail "a private master was started next to the external one"

  launch withsim --sim --headless --duration 8
  wait_for_line withsim "^link UP" 60 || { cat "$tmp/withsim.log"; fail "with --sim the station never saw the link up"; }
  # Not `nodes | grep -q`: under pipefail, grep's early exit breaks the pipe of
  # a python still printing, and the pipeline fails although the node is there.
  registered=$(nodes)
  grep -qx /vap_sim_robot <<<"$registered" || fail "with --sim no simulator registered on the external master"
  wait "$script_pid"
  status=$?
  cat "$tmp/withsim.log"
  [[ $status -eq 0 ]] || fail "sim-stack --sim exited $status"
  grep -q "using the ROS master at $ROS_MASTER_URI; starting the simulator there (--sim)" "$tmp/withsim.log" ||
    fail "with --sim, sim-stack did not say it starts the simulator on the master"
  no_survivors
  kill -TERM "$test_master"
  wait "$test_master"
  test_master=
  ;;
loopback)
  ROS_HOSTNAME=$(hostname) launch run --headless --duration 60
  wait_for_line run "^link UP" 60 || { cat "$tmp/run.log"; fail "the station never saw the link up"; }
  mapfile -t pids < <(descendants "$script_pid")
  names_of "${pids[@]}"
  pid_pattern="pid=($(IFS='|'; echo "${pids[*]}")),"
  sockets=$(ss -Hltunp | grep -E "$pid_pattern")
  echo "$sockets"
  for name in 'ros(core|master)' vap-sim-robot vap-station-cli; do
    grep -Eq "\"$name\"" <<<"$sockets" || fail "no listening socket of $name to check"
  done
  exposed=$(awk '$5 !~ /^127\.0\.0\.1:/' <<<"$sockets")
  [[ -z $exposed ]] || fail "listening beyond loopback: $exposed"
  kill -TERM "$script_pid"
  wait "$script_pid"
  check_private_master run
  no_survivors
  ;;
signals)
  for signal in TERM INT; do
    launch "$signal" --headless
    wait_for_line "$signal" "^link UP" 60 || { cat "$tmp/$signal.log"; fail "the station never saw the link up"; }
    mapfile -t pids < <(descendants "$script_pid")
    names_of "${pids[@]}" | grep -qx vap-station-cli || fail "no station running"
    sent=$(date +%s%N)
    kill -"$signal" "$script_pid"
    for _ in $(seq 100); do
      kill -0 "$script_pid" 2>/dev/null || break
      sleep 0.1
    done
    ended_ms=$((($(date +%s%N) - sent) / 1000000))
    kill -KILL "$script_pid" 2>/dev/null
    wait "$script_pid"
    status=$?
    cat "$tmp/$signal.log"
    echo "SIG$signal: sim-stack exited $status after $ended_ms ms"
    [[ $signal == TERM ]] && expected=143 || expected=130
    ((ended_ms <= 5000)) || fail "sim-stack took $ended_ms ms to stop after SIG$signal (5000 allowed)"
    [[ $status -eq $expected ]] || fail "after SIG$signal sim-stack exited $status, not $expected"
    gone "${pids[@]}" || fail "after SIG$signal, processes it started are still alive: $(names_of "${pids[@]}")"
    grep -q "^vap-station-cli: stopping" "$tmp/$signal.log" || fail "the station was not stopped by its stop signal"
    check_private_master "$signal"
  done
  # A station that ignores SIGINT and SIGTERM is killed, still within 5 s.
  mkdir -p "$tmp/stubborn/app"
  ln -s "$build/app/vap-sim-robot" "$tmp/stubborn/app/vap-sim-robot"
  printf '#!/usr/bin/env bash\ntrap "" INT TERM\necho "stubborn station running"\nwhile :; do sleep 1; done\n' \
    >"$tmp/stubborn/app/vap-station-cli"
  chmod +x "$tmp/stubborn/app/vap-station-cli"
  VAP_BUILD_DIR=$tmp/stubborn launch stubborn --headless
  wait_for_line stubborn "^stubborn station running" 60 || { cat "$tmp/stubborn.log"; fail "the stubborn station never ran"; }
  sleep 1
  mapfile -t pids < <(descendants "$script_pid")
  sent=$(date +%s%N)
  kill -TERM "$script_pid"
  for _ in $(seq 100); do
    kill -0 "$script_pid" 2>/dev/null || break
    sleep 0.1
  done
  ended_ms=$((($(date +%s%N) - sent) / 1000000))
  cat "$tmp/stubborn.log"
  echo "SIGTERM, stubborn station: sim-stack ended after $ended_ms ms"
  ((ended_ms <= 5000)) || fail "with a station that ignores SIGINT and SIGTERM, sim-stack took $ended_ms ms to stop"
  wait "$script_pid"
  status=$?
  [[ $status -eq 143 ]] || fail "with a stubborn station, sim-stack exited $status after SIGTERM, not 143"
  gone "${pids[@]}" || fail "processes of the stubborn run are still alive: $(names_of "${pids[@]}")"
  no_survivors
  ;;
task)
  mkdir -p "$tmp/fake/app"
  # The stand-in station waits (up to 5 s) for the stand-in simulator to have
  # printed its arguments: it exits at once, and sim-stack then stops the
  # simulator, which under load could be before its line was out.
  printf '#!/usr/bin/env bash\necho "sim args: $*"\ntouch %q\nexec sleep 30\n' "$tmp/sim-started" >"$tmp/fake/app/vap-sim-robot"
  for station in vap-station vap-station-cli; do
    printf '#!/usr/bin/env bash\nfor _ in $(seq 50); do [[ -e %q ]] && break; sleep 0.1; done\necho "station args: $*"\n' \
      "$tmp/sim-started" >"$tmp/fake/app/$station"
  done
  chmod +x "$tmp/fake/app/"*
  cluttered_task="--task $root/resources/tasks/bin-picking-cluttered-trial2.yaml"
  run_fake() {
    local name=$1
    shift
    rm -f "$tmp/sim-started"
    QT_QPA_PLATFORM=offscreen VAP_BUILD_DIR=$tmp/fake launch "$name" "$@"
    wait "$script_pid" || fail "sim-stack $* exited $?: $(cat "$tmp/$name.log")"
    grep "^station args:" "$tmp/$name.log" || fail "the stand-in station did not run: $(cat "$tmp/$name.log")"
  }
  run_fake cluttered --cluttered --duration 1
  grep -q -- "$cluttered_task" "$tmp/cluttered.log" || fail "--cluttered did not pass the cluttered task"
  grep -q -- "^sim args: .*_profile:=cluttered" "$tmp/cluttered.log" || fail "--cluttered did not start the cluttered profile's world: $(cat "$tmp/cluttered.log")"
  run_fake own --cluttered --station-arg --task --station-arg my.yaml
  grep -q -- "--task my.yaml$" "$tmp/own.log" || fail "the caller's --task was not the only one"
  grep -q "trial2" "$tmp/own.log" && fail "the cluttered task was added beside the caller's"
  run_fake plain --duration 1
  grep -q -- "--task" "$tmp/plain.log" && fail "without --cluttered a task was passed"
  grep -q -- "^sim args: .*_profile:=uncluttered" "$tmp/plain.log" || fail "without --cluttered the simulator did not get the uncluttered profile: $(cat "$tmp/plain.log")"
  run_fake headless --cluttered --headless
  grep -q -- "--task" "$tmp/headless.log" && fail "the headless core was given --task"
  no_survivors
  ;;
*) fail "unknown mode '$mode'" ;;
esac
echo "PASS"
