# The source study's static case as farmcover can complete it: the K = 3 static obstacles are cells that
# are not part of the field (never covered, never entered), so 33 cells remain and the lower bound is
# 32 steps (the study's minimum). scenarios/study_6x6_static.yaml keeps them as static shadows instead,
# which farmcover counts as field cells that can never be covered (no episode completes there).
name: study_6x6_static_blocked
description: Source-study replication, 6×6 grid, one UAV, K = 3 static obstacles as blocked cells.
field:
  grid: {rows: 6, cols: 6, blocked: [[1, 4], [3, 1], [4, 4]]}
cell:
  size_m: 10
fleet:
  count: 1
  start: [[0, 0]]
clouds:
  model: none
rewards: {new_cell: 10, collision: -1, revisit: -0.1}
observation:
  preset: study
episode:
  max_steps: 400
