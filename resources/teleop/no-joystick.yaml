# Teleop configuration for headless runs without a joystick (scripted trials
# on the simulator, `vap-station --trials N --config this-file`): autonomous
# modules move the robot with no joystick connected. The joystick carries the
# operator's e-stop, so do not use this with a real robot unless another
# e-stop is at hand: what remains is the station window's Space key, the
# station/estop topic (`rostopic pub -1 station/estop std_msgs/Bool true`) and,
# for vap-station-cli, SIGUSR1. Everything else keeps the defaults of
# resources/teleop/teleop.yaml.
format: vap-teleop/1
control_loop:
  safety:
    joystick_required_for_autonomy: false
