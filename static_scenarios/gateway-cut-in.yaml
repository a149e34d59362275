name: gateway-cut-in
description: "A wall with one gate (paper Fig. 5): a dense mid-line stream does not yield; cut in behind an agent and follow it."
# Same layout as gateway-yield. The mid line holds an agent on every other cell, all moving up
# every tick and re-entering at the bottom: entering the cell an agent has just left is safe,
# standing in front of one is a collision.
map: |
  .....
  .....
  .....
  .....
  ##.##
  .....
  .....
  .....
  .....
  .....
starts: [[1, 0], [3, 0], [0, 0], [4, 0], [1, 1], [3, 1]]
waypoints: [[1, 8]]
commands: [up, left, stop, right, down]
open_edges: [top, bottom]
horizon: 40
agents:
  - name: a1
    start: [2, 8]
    motion: {type: ahead, direction: up, respawn: true}
  - name: a2
    start: [2, 6]
    motion: {type: ahead, direction: up, respawn: true}
  - name: a3
    start: [2, 4]
    motion: {type: ahead, direction: up, respawn: true}
  - name: a4
    start: [2, 2]
    motion: {type: ahead, direction: up, respawn: true}
  - name: a5
    start: [2, 0]
    motion: {type: ahead, direction: up, respawn: true}
