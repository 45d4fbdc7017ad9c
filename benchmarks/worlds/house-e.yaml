# house-e: a small residential storey neither study flies (made at stop 38, after every SLAM default
# was set; nothing is tuned on it). A 12 m x 10 m floor: a 1.4 m hallway (y 4.3 .. 5.7) from the
# west wall to a 4 m x 10 m living room along the east side (x 8 .. 12, opening at the hallway's
# end, a 0.8 m kitchen island at (10.2, 7.5)), two rooms south of the hallway (3.5 m and 4.5 m wide,
# 4.3 m deep) and two north (4 m wide, 4.3 m deep), 1.0 m doors. Unlike office-c its rooms are
# mostly within the 2.75 m reach from their middle; the living room is not, along its length.
#   tofslam pipeline --world benchmarks/worlds/house-e.yaml --mission benchmarks/worlds/house-e.csv \
#       --model physical --out runs/house-e
name: house-e
description: unseen test building - a hallway, four rooms and a long living room
footprint_xy: [[-0.1, -0.1], [12.1, -0.1], [12.1, 10.1], [-0.1, 10.1]]
floors:
  - name: ground
    elevation_m: 0.0
    storey_height_m: 2.6
    slab_thickness_m: 0.2
    has_ceiling: true
    walls:
      - points_xy: [[0, 0], [12, 0], [12, 10], [0, 10]]
        closed: true
        thickness_m: 0.2
      - points_xy: [[0, 4.3], [8, 4.3]]
        thickness_m: 0.12
        doors: [{at_m: 1.75, width_m: 1.0}, {at_m: 5.25, width_m: 1.0}]
      - points_xy: [[0, 5.7], [8, 5.7]]
        thickness_m: 0.12
        doors: [{at_m: 3.0, width_m: 1.0}, {at_m: 7.0, width_m: 1.0}]
      - points_xy: [[8, 0], [8, 10]]
        thickness_m: 0.15
        doors: [{at_m: 5.0, width_m: 1.4}]
      - {points_xy: [[3.5, 0], [3.5, 4.3]], thickness_m: 0.12}
      - {points_xy: [[4, 5.7], [4, 10]], thickness_m: 0.12}
    square_columns:
      - {centre_xy: [10.2, 7.5], width_m: 0.8}
