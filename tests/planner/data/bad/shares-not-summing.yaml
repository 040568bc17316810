# expect: 20:11: shares of a group of node 'n_a' sum to 0.9, not 1
# rule: shares not summing to 1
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
        - edges: [{to: n_b, share: 0.6}, {to: G, share: 0.3}]
      on_failure: {cost: 1, goto: S}
    - id: n_b
      subtask: b
      next: [{to: G}]
    - id: G
