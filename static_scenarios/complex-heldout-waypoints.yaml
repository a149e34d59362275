name: complex-heldout-waypoints
description: "Held-out test of complex: the same building and agents, a different tour of six waypoints (never used for training)."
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
waypoints: [[6, 14], [13, 15], [22, 12], [14, 8], [20, 4], [5, 2]]
commands: [up, left, stop, right, down]
horizon: 250
agents:
  - name: corridor-east
    start: [2, 8]
    motion: {type: script, moves: RRRRRRRRRRLLLLLLLLLL, loop: true}
  - name: corridor-west
    start: [22, 9]
    motion: {type: script, moves: LLLLLLLLLLRRRRRRRRRR, loop: true}
  - name: room-nw
    start: [4, 15]
    motion: {type: script, moves: RRRDDDLLLUUU, loop: true}
  - name: room-n
    start: [10, 15]
    motion: {type: script, moves: RRRRDDDDLLLLUUUU, loop: true}
  - name: room-ne
    start: [18, 11]
    motion: {type: script, moves: UUUURRRRDDDDLLLL, loop: true}
  - name: room-sw
    start: [4, 1]
    motion: {type: script, moves: RRRUUUULLLDDDD, loop: true}
  - name: door-walker
    start: [10, 2]
    motion: {type: script, moves: UUUUUSSSDDDDDSSS, loop: true}
  - name: room-se
    start: [18, 5]
    motion: {type: script, moves: DDDDRRRRUUUULLLL, loop: true}
  - name: door-guard
    start: [15, 13]
    motion: {type: script, moves: RRSSLLSS, loop: true}
