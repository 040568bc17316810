# expect: 4:7: 'name' must be a scalar, found a list
# rule: billion laughs: nine levels of nine aliases (10^9 leaves if expanded)
format: vap-task/1
name: [&a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol],
       &a1 [*a0, *a0, *a0, *a0, *a0, *a0, *a0, *a0, *a0],
       &a2 [*a1, *a1, *a1, *a1, *a1, *a1, *a1, *a1, *a1],
       &a3 [*a2, *a2, *a2, *a2, *a2, *a2, *a2, *a2, *a2],
       &a4 [*a3, *a3, *a3, *a3, *a3, *a3, *a3, *a3, *a3],
       &a5 [*a4, *a4, *a4, *a4, *a4, *a4, *a4, *a4, *a4],
       &a6 [*a5, *a5, *a5, *a5, *a5, *a5, *a5, *a5, *a5],
       &a7 [*a6, *a6, *a6, *a6, *a6, *a6, *a6, *a6, *a6],
       &a8 [*a7, *a7, *a7, *a7, *a7, *a7, *a7, *a7, *a7],
       *a8]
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
