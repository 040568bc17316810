format: vap-task/1
name: Full example
cost_unit: min
subtasks:
  - id: select
    name: Object selection
    behavior: object_selection
    autonomous: {p: 0.7, cost: 5.4}
    manual: {p: 0.6, cost: 3.2}
  - id: xy
    autonomous: {p: 0.9, cost: 2}
    manual: {p: 0.5, cost: 1.5}
  - id: grasp
    manual: {p: 0.8, cost: 5.2}
graph:
  start: S
  goal: G
  nodes:
    - id: S
      next: [{to: n_select}]
    - id: n_select
      subtask: select
      next:
        - {to: n_xy}
        - edges: [{to: n_a, share: 0.6}, {to: n_b, share: 0.4}]
          when: {xy: manual}
          on_failure: {cost: 4}
        - edges: [{to: n_a}, {to: n_b}, {to: n_xy}]
        - {to: n_a, p: 0.25, when: {select: autonomous, xy: manual}, on_failure: {cost: 1, goto: n_a}}
      on_failure: {cost: 10, goto: S}
    - id: n_xy
      subtask: xy
      next:
        - edges:
            - {to: n_grasp, p: {autonomous: 0.5, manual: 0.25}}
            - {to: n_fix, p: {autonomous: 0.25, manual: 0.5}}
      on_failure:
        autonomous: {cost: 8, goto: S}
        manual: {cost: 2}
    - id: n_a
      next: [{to: n_grasp}]
    - id: n_b
      next: [{edges: [{to: n_grasp}, {to: n_fix}]}]
    - id: n_fix
      subtask: grasp
      next: [{to: G}]
      on_failure: {goto: n_select}
    - id: n_grasp
      subtask: grasp
      next: [{to: G}]
      on_failure: {manual: {cost: 0.5, goto: n_grasp}}
    - id: G
# Every key of docs/task-files.md §2 (and the loader's `behavior`) at least once.
# task_loader_test.cpp checks the lines and columns of items above, so keep
# this comment last; mutation_test.cpp mutates this text as one of its seeds.
