# expect: 21:11: node id '9b' is not a valid id
# rule: id starting with a digit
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
      next: [{to: 9b}]
      on_failure: {cost: 1, goto: S}
    - id: 9b
      subtask: b
      next: [{to: G}]
    - id: G
