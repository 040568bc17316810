# expect: 10:17: must be in [0, 1], found -0.1
# rule: p < 0
format: vap-task/1
name: t
subtasks:
  - id: a
    autonomous: {p: 0.9, cost: 1}
    manual: {p: 0.8, cost: 2}
  - id: b
    manual: {p: -0.1, cost: 1}
graph:
  start: S
  goal: G
  nodes:
    - id: S
      next: [{to: n_a}]
    - id: n_a
      subtask: a
      next: [{to: n_b}]
      on_failure: {cost: 1, goto: S}
    - id: n_b
      subtask: b
      next: [{to: G}]
    - id: G
