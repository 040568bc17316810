# A small bin-picking task for the vap-stats tests (tests/planner/session_stats_test.cpp).
# The subtasks are deliberately not in id order (xy, select, grasp), so the
# tests can tell the task's order from the ids' order.
format: vap-task/1
name: stats-test
cost_unit: s
subtasks:
  - id: xy                      # block-style modules
    name: XY positioning
    autonomous:
      p: 0.7      # from the thesis
      cost: 5.9
    manual:
      p: 0.7
      cost: 4.2
  - id: select
    autonomous: {p: 0.5, cost: 3}     # flow style
    manual: {p: "0.6", cost: 5.9}     # a quoted number
  - id: grasp
    manual: {p: 0.8, cost: 4.1}       # fixed: manual only
  - id: inspect                       # never recorded: keeps its values
    autonomous: {p: 0.9, cost: 1.5}
    manual: {p: 0.95, cost: 2.5}
graph:
  start: S
  goal: G
  nodes:
    - id: S
      next: [{to: n_select}]
    - id: n_select
      subtask: select
      next: [{to: n_xy}]
      on_failure: {cost: 3, goto: S}
    - id: n_xy
      subtask: xy
      next: [{to: n_grasp}]
      on_failure: {cost: 3, goto: S}
    - id: n_grasp
      subtask: grasp
      next: [{to: n_inspect}]
      on_failure: {cost: 3, goto: S}
    - id: n_inspect
      subtask: inspect
      next: [{to: G}]
    - id: G
