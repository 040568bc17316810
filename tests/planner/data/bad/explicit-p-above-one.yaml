# expect: 20:11: explicit probabilities of a group of node 'n_a' sum to 1.1 (above 1) for the autonomous module
# rule: explicit probabilities summing above 1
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
      next:
        - edges: [{to: n_b, p: {autonomous: 0.5, manual: 0.5}}, {to: G, p: {autonomous: 0.6, manual: 0.1}}]
      on_failure: {cost: 1, goto: S}
    - id: n_b
      subtask: b
      next: [{to: G}]
    - id: G
