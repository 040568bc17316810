# Bin picking, cluttered workspace: the task graph of the cluttered study
# (resources/studies/bin-picking-cluttered.yaml).
#
# The subtasks, their p and cost (only the prior: the study replaces them with
# its estimates) and the orders of the subtasks are those of
# bin-picking-cluttered-trial3.yaml (thesis §6.1; TABLE 6.2, cluttered
# columns). Like that file's, this graph is a reconstruction: the thesis's
# figure 6.2 is not in its text (that file says what it is built from).
# What this file adds is state the thesis's model leaves out: WHO CHOSE THE
# OBJECT, and for the grasp, WHO LOWERED THE FINGERS.
#
# Why: VAP+ takes a module's success to depend on the module only. In the
# simulated cluttered study it does not. Counted over three full study runs
# (docs/studies.md, "Modules that depend on what ran before"):
#   - the robot's height succeeded 358 of 411 times on an object the robot
#     had chosen (0.87), 85 of 135 on one the operator had chosen (0.63): a
#     person takes the object with the most room between the boxes, the robot
#     the one whose finger positions are clear in depth, and the robot's
#     descent refuses an object whose finger lands on a taller neighbour;
#   - the robot's grasp held 309 of 434 times after its own height (0.71),
#     59 of 111 after the operator's (0.53): it closes from where the
#     operator left the fingers;
#   - and the other way round: the operator's grasp held 46% of the time in
#     all-manual trials, after its own height, but a study whose levels 3
#     and 4 had the operator grasp after the robot's height measured them at
#     18.3 and 13.0 s against 31.1 and 20.1 s predicted with that 46%.
# A plan fixes each subtask's mode, so under one plan the object is always
# chosen by the same agent: the copies of the nodes below, selected by
# `when: {select: ...}` and `when: {height: ...}`, are one path per plan, and
# with the study's per-node estimates each copy gets the success measured in
# its own context. With one p for every copy this file gives every plan
# exactly the expected cost of bin-picking-cluttered-trial3.yaml (a test
# checks it). The calibration samples the contexts with mixed plans besides
# all-manual and all-autonomous (the protocol's calibration.mixed); a copy
# no calibration trial ran keeps the module's pooled estimate.
#
# Graph (_r: the robot chose the object, _h: the operator did; the grasp
# nodes _m after the operator's height, _a after the robot's):
#   S --> n_select --(select autonomous)--> n_xy_r --> {height, yaw}_r in either order --> n_grasp_rm | n_grasp_ra --> G
#   |              +-(select manual)------> n_xy_h --> {height, yaw}_h in either order --> n_grasp_hm | n_grasp_ha --> G
#   +--(xy manual)--> n_xy_manual_first --> n_select_after_xy --> the same branches by the selection's mode
# Failures: every failure is a hard fault, reset R = 3 s, back to S (as the
# trial-3 file says why).
format: vap-task/1
name: bin-picking-cluttered-study
cost_unit: s
subtasks:
  - id: xy
    name: XY positioning (P1)
    behavior: xy_positioning
    autonomous: {p: 0.7, cost: 5.9}
    manual:     {p: 0.8, cost: 4.3}
  - id: yaw
    name: Rotation theta_z (P2)
    behavior: yaw_rotation
    autonomous: {p: 0.6, cost: 3.1}
    manual:     {p: 0.8, cost: 2.6}
  - id: select
    name: Object selection (P3)
    behavior: object_selection
    autonomous: {p: 0.5, cost: 3}
    manual:     {p: 0.8, cost: 5}
  - id: height
    name: Height (P4)
    behavior: height
    autonomous: {p: 0.6, cost: 2.5}
    manual:     {p: 0.9, cost: 4.7}
  - id: grasp
    name: Grasp and lift (P5)
    behavior: grasp_lift
    autonomous: {p: 0.7, cost: 2.9}
    manual:     {p: 0.7, cost: 4.5}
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
      next:
        - {to: n_xy_r, when: {select: autonomous}}
        - {to: n_xy_h, when: {select: manual}}
      on_failure: {cost: 3, goto: S}
    - id: n_xy_manual_first      # reached only in plans with xy manual
      subtask: xy
      next: [{to: n_select_after_xy}]
      on_failure: {cost: 3, goto: S}
    - id: n_select_after_xy
      subtask: select
      next:
        - {to: n_height_first_r, when: {select: autonomous}}   # "lower, then rotate"
        - {to: n_yaw_first_r, when: {select: autonomous}}      # "rotate, then lower"
        - {to: n_height_first_h, when: {select: manual}}
        - {to: n_yaw_first_h, when: {select: manual}}
      on_failure: {cost: 3, goto: S}
    # ---- the robot chose the object
    - id: n_xy_r
      subtask: xy
      next:
        - {to: n_height_first_r}
        - {to: n_yaw_first_r}
      on_failure: {cost: 3, goto: S}
    - id: n_height_first_r
      subtask: height
      next: [{to: n_yaw_second_r}]
      on_failure: {cost: 3, goto: S}
    - id: n_yaw_second_r
      subtask: yaw
      next:
        - {to: n_grasp_rm, when: {height: manual}}
        - {to: n_grasp_ra, when: {height: autonomous}}
      on_failure: {cost: 3, goto: S}
    - id: n_yaw_first_r
      subtask: yaw
      next: [{to: n_height_second_r}]
      on_failure: {cost: 3, goto: S}
    - id: n_height_second_r
      subtask: height
      next:
        - {to: n_grasp_rm, when: {height: manual}}
        - {to: n_grasp_ra, when: {height: autonomous}}
      on_failure: {cost: 3, goto: S}
    - id: n_grasp_rm             # after the operator's height
      subtask: grasp
      next: [{to: G}]            # a verified lift is the goal (§6.1)
      on_failure: {cost: 3, goto: S}
    - id: n_grasp_ra             # after the robot's height
      subtask: grasp
      next: [{to: G}]
      on_failure: {cost: 3, goto: S}
    # ---- the operator chose the object
    - id: n_xy_h
      subtask: xy
      next:
        - {to: n_height_first_h}
        - {to: n_yaw_first_h}
      on_failure: {cost: 3, goto: S}
    - id: n_height_first_h
      subtask: height
      next: [{to: n_yaw_second_h}]
      on_failure: {cost: 3, goto: S}
    - id: n_yaw_second_h
      subtask: yaw
      next:
        - {to: n_grasp_hm, when: {height: manual}}
        - {to: n_grasp_ha, when: {height: autonomous}}
      on_failure: {cost: 3, goto: S}
    - id: n_yaw_first_h
      subtask: yaw
      next: [{to: n_height_second_h}]
      on_failure: {cost: 3, goto: S}
    - id: n_height_second_h
      subtask: height
      next:
        - {to: n_grasp_hm, when: {height: manual}}
        - {to: n_grasp_ha, when: {height: autonomous}}
      on_failure: {cost: 3, goto: S}
    - id: n_grasp_hm             # after the operator's height
      subtask: grasp
      next: [{to: G}]
      on_failure: {cost: 3, goto: S}
    - id: n_grasp_ha             # after the robot's height
      subtask: grasp
      next: [{to: G}]
      on_failure: {cost: 3, goto: S}
    - id: G                      # goal: positive contact, object lifted
