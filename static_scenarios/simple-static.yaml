name: simple-static
description: "3x8 corridor with static obstacles (paper Fig. 2b): reach the top middle cell from any free cell."
# x is the column from the left, y the row from the bottom; the map is written top row first.
map: |
  ...
  .#.
  ...
  #..
  ...
  ..#
  ...
  .#.
# Every free cell but the goal is a start, so a learned command can be drawn per cell (Fig. 2c-e).
starts: [[0, 0], [2, 0],
         [0, 1], [1, 1], [2, 1],
         [0, 2], [1, 2],
         [0, 3], [1, 3], [2, 3],
         [1, 4], [2, 4],
         [0, 5], [1, 5], [2, 5],
         [0, 6], [2, 6],
         [0, 7], [2, 7]]
waypoints: [[1, 7]]
commands: [up, left, stop, right]
open_edges: [top, bottom]
horizon: 30
