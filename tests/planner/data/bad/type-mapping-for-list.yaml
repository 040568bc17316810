# expect: 23:13: 'next' of node 'n_b' must be a list, found a mapping
# rule: a mapping where a list is expected
format: vap-task/1
name: t
subtasks:
  - id: a
    autonomous: {p: 0.9, cost: 1}
    manual: {p: 0.8, cost: 2}
  - id: b
    manual: {p: 0.5, cost: 1}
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
      next: {to: G}
    - id: G
