# expect: 3:9: unsupported format 'vap-task/2'
# rule: wrong format
format: vap-task/2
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
      next: [{to: G}]
    - id: G
