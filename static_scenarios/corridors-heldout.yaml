name: corridors-heldout
description: "Narrow corridors with agents pacing across the crossings, three waypoints."
map: |
  #########################
  ###.########.########..##
  ###.########.########..##
  #.......................#
  #.......................#
  ###.########.########..##
  ###.########.########..##
  ###.########.########..##
  ###.########.########..##
  ###.########.########..##
  ###.########.########..##
  ###.########.########..##
  #.......................#
  #.......................#
  ###.########.########..##
  ###.########.########..##
  ###.########.########..##
  ###.########.########..##
  #.......................#
  #########################
starts: [[21, 8], [14, 6], [16, 16], [4, 16], [20, 16], [12, 17]]
waypoints: [[8, 16], [18, 16], [3, 4]]
horizon: 300
agents:
  - name: agent1
    start: [22, 6]
    motion: {type: script, moves: LLRR, loop: true}
  - name: agent2
    start: [2, 1]
    motion: {type: script, moves: RRLLLR, loop: true}
  - name: agent3
    start: [21, 15]
    motion: {type: script, moves: LRRL, loop: true}
  - name: agent4
    start: [22, 1]
    motion: {type: script, moves: RLLLRR, loop: true}
  - name: agent5
    start: [13, 15]
    motion: {type: script, moves: RRLLLLRR, loop: true}
  - name: agent6
    start: [12, 5]
    motion: {type: script, moves: UUDD, loop: true}
  - name: agent7
    start: [3, 13]
    motion: {type: script, moves: UUUUDDDD, loop: true}
  - name: agent8
    start: [10, 1]
    motion: {type: script, moves: RRRLLL, loop: true}
