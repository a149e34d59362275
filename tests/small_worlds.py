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
