"""Small scenario texts that several test modules share (not collected)."""

# A one-row dead end: the robot waits at the closed left end while an agent walks in and stays.
DEAD_END = """
name: dead-end
map: |
  .....
robot: [0, 0]
waypoints: [[4, 0]]
horizon: 20
agents:
  - name: intruder
    start: [2, 0]
    motion: {type: script, moves: "LL"}
"""

# Two rows; an agent stands in the bottom row between the start and the waypoint: driving
# straight right collides (avoidably: the top row is free).
BLOCKED_ROW = """
name: blocked-row
map: |
  .......
  .......
starts: [[0, 0], [0, 1]]
waypoints: [[6, 0]]
horizon: 30
agents:
  - name: sitter
    start: [3, 0]
    motion: {type: script, moves: "S", loop: true}
"""

# The same map without the agent (a held-out test where driving right succeeds).
OPEN_ROW = """
name: open-row
map: |
  .......
  .......
starts: [[0, 0]]
waypoints: [[6, 0]]
horizon: 30
"""
