# Bin picking, uncluttered workspace, trial 3 (third trial of each user).
#
# Source: thesis chapter 6,
# "Robotic bin-picking with VAP+":
#   - subtasks P1..P5 and their ordering constraints: §6.1;
#   - module success probabilities and times: TABLE 6.2, "Uncluttered" columns
#     ("Average Performance metrics for Cluttered and Uncluttered tasks,
#     Third trial"). Every p and cost below is copied from that table
#     unchanged (times in seconds; averages over the 25 subjects for manual modules).
#   - failure semantics: §6.2.1 (hard faults restart the whole process; soft
#     errors = the user re-attempts a subtask).
#
# The task graph is a RECONSTRUCTION. The thesis's figure 6.2 (the picking task
# graph T_G) is not in its text, only the constraints of §6.1 are. So the
# expected costs computed from this file will NOT equal the thesis's predicted
# costs in table 6.3 (uncluttered) / 6.4 (cluttered); the thesis also counts
# autonomy levels differently (see docs/task-files.md §4). The companion file
# bin-picking-cluttered-trial3.yaml has the same graph with the other columns.
#
# Graph (every path runs all five subtasks once, P5 grasp last):
#   S --> n_select --> n_xy --+--> n_height_first --> n_yaw_second --+--> n_grasp --> G
#   |                         +--> n_yaw_first --> n_height_second --+
#   +--(xy manual)--> n_xy_manual_first --> n_select_after_xy --+ (same two branches)
#   * "A1 must be preceded by P3" (§6.1): the only path for autonomous XY is
#     select -> xy. Manual XY needs no selection first, so a second group at S,
#     enabled only in plans that run xy manually, positions the camera over the
#     object by hand and then selects it (this also suits the autonomous
#     selector, which picks the item nearest the centre of the view, §6.2.1).
#   * "P2 and P4 are generally interchangeable, but both must precede P5" (§6.1):
#     after XY and selection there are two single-edge groups (model II choice):
#     lower then rotate, or rotate then lower.
#   * Both choices run the same two modules with the same numbers, in either
#     order. Because a failure restarts the task, the order still matters:
#     E(a then b) - E(b then a) = c_a*(1-p_b) - c_b*(1-p_a), so the planner puts
#     first the step with the smaller cost/(1-p). (§6.2.1 reports "lower, then
#     rotate" tended to work better for users; the tables carry no such effect,
#     so it is not modelled, but that branch is listed first so it wins ties.)
#   * Starting with P2 is left out, as the thesis's T_G leaves it out (§6.1).
#
# Failures: the tables' failure rates count hard faults (§6.2.1: collisions,
# failed grasp, lost tracking; "the entire process must be restarted"), and for
# manual modules also soft errors; the tables do not split the two, so every
# failure is treated as a hard fault: pay the reset cost and go back to S.
# (Were the soft errors known, a manual re-attempt would be written per module:
# on_failure: {autonomous: {cost: 3, goto: S}, manual: {cost: 0, goto: <node>}}.)
# Reset cost R = 3 s: returning the arm to the stored imaging pose (fig. 6.1) is
# one straight, perception-free move under the V_LIM = 0.40 m/s cap (§4.1.16);
# we take it as about one autonomous XY move (2.8 s in tables 6.1/6.2), rounded
# up. This is our assumption (the thesis gives no reset time); the same R is used
# in all four bin-picking files, cluttered too, since the return needs no vision.
format: vap-task/1
name: bin-picking-uncluttered-trial3
cost_unit: s
subtasks:                        # thesis order P1..P5; all five are switchable
  - id: xy
    name: XY positioning (P1)
    behavior: xy_positioning
    autonomous: {p: 0.7, cost: 2.8}
    manual:     {p: 0.8, cost: 2.4}
  - id: yaw
    name: Rotation theta_z (P2)
    behavior: yaw_rotation
    autonomous: {p: 0.9, cost: 4.9}
    manual:     {p: 0.9, cost: 3}
  - id: select
    name: Object selection (P3)
    behavior: object_selection
    autonomous: {p: 0.7, cost: 5.4}
    manual:     {p: 0.7, cost: 1.9}
  - id: height
    name: Height (P4)
    behavior: height
    autonomous: {p: 0.9, cost: 4.1}
    manual:     {p: 0.9, cost: 6.3}
  - id: grasp
    name: Grasp and lift (P5)
    behavior: grasp_lift
    autonomous: {p: 0.8, cost: 1.9}
    manual:     {p: 0.8, cost: 4.2}
graph:
  start: S
  goal: G
  nodes:
    - id: S                      # arm in the imaging pose, whole workspace in view
      next:
        - {to: n_select}         # select first: required before autonomous XY
        - {to: n_xy_manual_first, when: {xy: manual}}   # manual XY may come first
    - id: n_select
      subtask: select
      next: [{to: n_xy}]
      on_failure: {cost: 3, goto: S}        # hard fault: reset R, restart
    - id: n_xy
      subtask: xy
      next:
        - {to: n_height_first}   # "lower, then rotate"
        - {to: n_yaw_first}      # "rotate, then lower"
      on_failure: {cost: 3, goto: S}
    - id: n_xy_manual_first      # reached only in plans with xy manual
      subtask: xy
      next: [{to: n_select_after_xy}]
      on_failure: {cost: 3, goto: S}
    - id: n_select_after_xy
      subtask: select
      next:
        - {to: n_height_first}
        - {to: n_yaw_first}
      on_failure: {cost: 3, goto: S}
    - id: n_height_first
      subtask: height
      next: [{to: n_yaw_second}]
      on_failure: {cost: 3, goto: S}
    - id: n_yaw_second
      subtask: yaw
      next: [{to: n_grasp}]
      on_failure: {cost: 3, goto: S}
    - id: n_yaw_first
      subtask: yaw
      next: [{to: n_height_second}]
      on_failure: {cost: 3, goto: S}
    - id: n_height_second
      subtask: height
      next: [{to: n_grasp}]
      on_failure: {cost: 3, goto: S}
    - id: n_grasp
      subtask: grasp
      next: [{to: G}]            # a verified lift is the goal (§6.1)
      on_failure: {cost: 3, goto: S}        # failed grasp is a hard fault (§6.2.1)
    - id: G                      # goal: positive contact, object lifted
