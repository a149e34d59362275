name: complex-heldout-agents
description: "Held-out test of complex: the same building and waypoints, different agent scripts (never used for training)."
# Rooms: bottom row (y 1..6) and top row (y 11..16), joined by the corridor y 8..9 through
# two-cell doors; rooms of a row are joined by one-cell doors in the walls x = 8 and x = 16.
map: |
  #########################
  #.......#.......#.......#
  #.......#.......#.......#
  #...............#.......#
  #.......#...............#
  #..#....#....#..#....#..#
  #.......#.......#.......#
  ###..#######..#######..##
  #.......................#
  #.......................#
  ##..######..#######..####
  #.......#.......#.......#
  #.......#....#..#.......#
  #...............#.......#
  #.......#...............#
  #..#....#.......#.......#
  #.......#.......#.......#
  #########################
starts: [[1, 1], [3, 5], [6, 2], [1, 8], [5, 3]]
waypoints: [[12, 4], [21, 2], [22, 8], [20, 15], [11, 13], [3, 14]]
commands: [up, left, stop, right, down]
horizon: 250
agents:
  - name: corridor-east
    start: [6, 9]
    motion: {type: script, moves: RRRRRRRRSSLLLLLLLLSS, loop: true}
  - name: corridor-west
    start: [20, 8]
    motion: {type: script, moves: LLLLLLLLLLLLRRRRRRRRRRRR, loop: true}
  - name: room-nw
    start: [2, 11]
    motion: {type: script, moves: UUUURRRRDDDDLLLL, loop: true}
  - name: room-n
    start: [14, 11]
    motion: {type: script, moves: LLLLUUUURRRRDDDD, loop: true}
  - name: room-ne
    start: [23, 16]
    motion: {type: script, moves: LLLLLDDDDDRRRRRUUUUU, loop: true}
  - name: room-sw
    start: [7, 5]
    motion: {type: script, moves: LLLDDDRRRUUU, loop: true}
  - name: door-walker
    start: [20, 3]
    motion: {type: script, moves: UUUUSSDDDDSS, loop: true}
  - name: room-se
    start: [23, 1]
    motion: {type: script, moves: UUUUULLLLDDDDDRRRR, loop: true}
  - name: room-s
    start: [10, 1]
    motion: {type: script, moves: RRRRSSLLLLSS, loop: true}
