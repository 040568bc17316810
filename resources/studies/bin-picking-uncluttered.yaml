# The thesis's bin-picking study (chapter 6), uncluttered workspace, as a
# vap-study protocol (docs/studies.md). Run it with
#   vap-study resources/studies/bin-picking-uncluttered.yaml --out DIR --fast
# Sizes follow the thesis: 25 subjects, three trials each per mode, the third
# trial feeding the estimates (§6.1, table 6.2), 10 trials per level (§6.3).
format: vap-study/1
name: bin-picking-uncluttered
task: ../tasks/bin-picking-uncluttered-trial3.yaml   # its p and cost are only the prior: estimates replace them
profile: uncluttered
profiles_file: ../sim/scene-profiles.yaml
seed: 1
max_trial_s: 240            # simulated seconds before a trial is stopped (counts as a failure)
subjects:
  count: 25
  population_seed: 1
calibration:
  trials_per_mode: 3        # all-manual and all-autonomous, alternating
  estimate_from_trial: 3    # the practised third trial, as table 6.2
  rotate_branches: true     # every transition of the task graph is sampled (§5.2)
validation:
  planner: vap+
  trials_per_level: 10
  levels: all
