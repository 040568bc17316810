# The thesis's bin-picking study (chapter 6), cluttered workspace, as a
# vap-study protocol (docs/studies.md). Run it with
#   vap-study resources/studies/bin-picking-cluttered.yaml --out DIR --fast
# Sizes follow the thesis: 25 subjects, three trials each per mode, the third
# trial feeding the estimates (§6.1, table 6.2), 10 trials per level (§6.3).
format: vap-study/1
name: bin-picking-cluttered
# The thesis's cluttered task (trial 3's table as the prior: estimates replace
# its p and cost), with who chose the object and who lowered the fingers as
# part of the graph: see that file for why and the numbers.
task: ../tasks/bin-picking-cluttered-study.yaml
profile: cluttered
profiles_file: ../sim/scene-profiles.yaml
seed: 1
max_trial_s: 240            # simulated seconds before a trial is stopped (counts as a failure)
# After a hard fault the bin is laid out again (a new scene), so that every
# restart is an attempt like the first, as the expected cost assumes: a scene
# left as it was let one that an agent cannot do fail every restart until the
# trial's limit (docs/studies.md, "What it does").
restart_scene: new
subjects:
  count: 25
  population_seed: 1
calibration:
  trials_per_mode: 3        # all-manual and all-autonomous, alternating
  estimate_from_trial: 3    # the practised third trial, as table 6.2
  rotate_branches: true     # every transition of the task graph is sampled (§5.2)
  # One p per module and node, not the thesis's one p per module: the graph
  # lowers then rotates or rotates then lowers, and the order can change how
  # often the lowering and the rotation succeed (the thesis's users did better
  # lowering first, §6.2.1; in the simulator a rotation next to a tall object
  # can hit it). A plan always takes one branch, where a p pooled over both
  # describes neither. Whether the effect is there is tested by the report's
  # assumption table (its `node (Fisher)` rows). Each node's p rests on fewer
  # runs than the pooled one, so it is less certain (wider intervals).
  per_node: true
  # Plans besides all-manual and all-autonomous, in the counted (third)
  # round: the robot working on the operator's choice; the robot's grasp after
  # the operator's height; the operator's grasp after the robot's height, on
  # the operator's choice and on the robot's. The task graph gives those
  # contexts nodes of their own, which all-or-nothing trials never visit.
  mixed:
    - manual: [select]
    - autonomous: [grasp]
    - manual: [select, grasp]
    - manual: [grasp]
validation:
  planner: vap+
  trials_per_level: 10
  levels: all
