# Disinfection (ARNA sanitisation of a door handle), average user.
#
# Source: thesis chapter 5, "Robotic disinfection with VAP+":
#   - subtasks P1..P7: §5.2; which subtasks may be skipped: §5.2 ("manual
#     execution of P4 can lead directly to P6, but P5 is necessary after
#     autonomous execution"; "the target identification stage is unnecessary when
#     the alignment is performed by the operator, but is required for autonomous
#     alignment");
#   - failure model of each subtask (I, II or III) and where failures go: §5.2
#     items 1-7; the models themselves: §3.3 (eq. 3.8-3.15);
#   - module success probabilities and times: TABLE 5.1 ("Average Performance
#     metrics", 15 operators), autonomous and manual columns. Every p and cost
#     below is copied from that table unchanged (times in seconds).
#
# The task graph is a RECONSTRUCTION. The thesis's figure 5.1 (the ARNA task
# graph T_G with its groups) is not in its text, only the rules quoted above
# are, and the thesis does not give its failure costs. So the expected costs
# computed from this file will NOT equal the thesis's costs in table 5.2; the thesis
# also counts autonomy levels differently (see docs/task-files.md §4).
# disinfection-low-performer.yaml has the same graph with that user's manual numbers.
#
# Graph (success edges; failure transitions are listed below):
#   S --+------------------------------> n_align   (only when alignment is manual)
#       +--> n_target --> n_align --> n_track --> n_kin --+--> n_mode --> n_place --> n_cover --> G
#                                                         +--(kinematics manual)--> n_place
#   * S -> n_target is not guarded: with manual alignment target identification
#     is "unnecessary" but not forbidden, so the planner chooses (it is never the
#     cheaper group here); with autonomous alignment it is the only enabled group.
#   * n_kin -> n_mode is not guarded either (manual bounds "can" skip P5), while
#     n_kin -> n_place needs manual kinematics (P5 is necessary after A4).
#   So every one of the 2^7 plans has an enabled group at every node.
#
# Failure transitions (cost paid, then the run continues at goto):
#   R = 17 s is the reset cost used by every "goto: S": retract the tool and drive
#   the base back to a start pose. The thesis gives no reset time; we take one
#   autonomous alignment manoeuvre (17 s, table 5.1), the only measured base
#   motion, and use it in both disinfection files. The work lost by a reset is
#   not put into R: going back to S makes the planner charge it (E(S)), which is
#   the thesis's "difference between expected cost and the cost at this step".
#   P1 target_id, model III: failure is rectified later ("a transition to the
#       object tracking state"): the operator aligns the robot by hand (autonomous
#       alignment needs a target), then P3 re-acquires the target. Cost = the
#       corrective step = one manual alignment, 35 s (table 5.1).
#   P2 alignment, model III: "rectifiable with intervention", cost "likewise the
#       feedforward cost": one manual (re-)alignment, 35 s (table 5.1), then on to
#       the object-tracking corrections.
#   P3 object_track, model I: cascade failure -> reset (R, goto S).
#   P4 kinematics, model II: autonomous failure -> reset (R, goto S); manual
#       failure "need only fail back to target alignment" -> goto n_align, cost 0
#       (re-running alignment and tracking is charged by those nodes).
#   P5 tracking_mode, model I: like P3 -> reset (R, goto S).
#   P6 placement, model II (mixed, failure depends on the module); the thesis
#       names only the model, so the targets are our assumption: the robot does
#       not re-attempt a module by itself (thesis §6.2.1), so an autonomous miss
#       is corrected by the operator, as for P1/P2: one manual placement,
#       15 s (table 5.1), then on to coverage (goto n_cover); a manual miss is a
#       soft error, the operator re-attempts (goto n_place, cost 0).
#   P7 coverage, model III: "the coverage algorithm is contingent on placement
#       ... all failures must transition to earlier states": goto n_place
#       (re-place the end effector, then run the trajectory again). Cost 0: the
#       aborted trajectory's time is already in the module's cost per execution.
#
# Note on magnitudes: §5.2 records a significant fault as a failure of every
# module run before it, so the table probabilities are low (down to 0.13), and
# with the reset and retry loops above (every failure is paid for by running
# modules again) the expected costs come out in the hundreds to thousands of
# seconds, far above the thesis's 42-79 s in tables 5.2 and 5.4, whose failure
# costs and graph are not given. That is a property of the data under this
# model, not a mistake in the numbers.
format: vap-task/1
name: disinfection-average
cost_unit: s
subtasks:                        # thesis order P1..P7; all seven are switchable
  - id: target_id
    name: Target identification (P1)
    autonomous: {p: 0.9, cost: 24}
    manual:     {p: 0.37, cost: 36}
  - id: alignment
    name: Alignment of robot to target (P2)
    autonomous: {p: 0.5, cost: 17}
    manual:     {p: 0.32, cost: 35}
  - id: object_track
    name: Corrections to object tracking (P3)
    autonomous: {p: 0.41, cost: 13}
    manual:     {p: 0.16, cost: 49}
  - id: kinematics
    name: Assignment of kinematic bounds (P4)
    autonomous: {p: 0.67, cost: 15}
    manual:     {p: 0.23, cost: 47}
  - id: tracking_mode
    name: Measurement and tracking mode selection (P5)
    autonomous: {p: 0.36, cost: 24}
    manual:     {p: 0.15, cost: 13}
  - id: placement
    name: Placement of end-effector (P6)
    autonomous: {p: 0.16, cost: 11}
    manual:     {p: 0.27, cost: 15}
  - id: coverage
    name: Tracking of coverage trajectory (P7)
    autonomous: {p: 0.13, cost: 21}
    manual:     {p: 0.15, cost: 13}
graph:
  start: S
  goal: G
  nodes:
    - id: S                      # robot in a random orientation facing the door handle
      next:
        - {to: n_target}         # identify, then align (needed for autonomous alignment)
        - {to: n_align, when: {alignment: manual}}   # the operator aligns without P1
    - id: n_target
      subtask: target_id
      next: [{to: n_align}]
      on_failure: {cost: 35, goto: n_track}      # model III: manual alignment, then P3
    - id: n_align
      subtask: alignment
      next: [{to: n_track}]
      on_failure: {cost: 35, goto: n_track}      # model III: intervention, feed-forward cost
    - id: n_track
      subtask: object_track
      next: [{to: n_kin}]
      on_failure: {cost: 17, goto: S}        # model I: cascade failure, reset
    - id: n_kin
      subtask: kinematics
      next:
        - {to: n_mode}                             # required after autonomous bounds
        - {to: n_place, when: {kinematics: manual}}   # manual bounds skip P5
      on_failure:                                # model II: depends on the module
        autonomous: {cost: 17, goto: S}
        manual: {cost: 0, goto: n_align}
    - id: n_mode
      subtask: tracking_mode
      next: [{to: n_place}]
      on_failure: {cost: 17, goto: S}        # model I: reset
    - id: n_place
      subtask: placement
      next: [{to: n_cover}]
      on_failure:                                # model II (our choice of targets)
        autonomous: {cost: 15, goto: n_cover}   # operator corrects the placement
        manual: {cost: 0, goto: n_place}           # soft error: re-attempt
    - id: n_cover
      subtask: coverage
      next: [{to: G}]
      on_failure: {cost: 0, goto: n_place}         # model III: back to placement
    - id: G                      # handle covered
