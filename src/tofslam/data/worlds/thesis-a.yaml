# thesis-a: the two-storey test building of the thesis (section 3.3.3, Figure 3.7).
# Same plan on both storeys; the ground floor (floor 0, z = 0) also has the staircase, the three
# big windows and a ceiling (the upper floor's slab). The upper floor (z = 3) is open on top.
# Ground floor clear height 2.8 m (slab 0.2 m), upper floor walls 3.0 m.
# Outer walls 0.2 m, inner walls 0.15 m, doors 1.2 m wide x 2.1 m high.
#
# Rooms (clear interior, map frame x/y in metres; same on both floors unless noted):
#   S1  small room    x  0.10 ..  2.525   y  0.10 ..  2.925
#   S2  small room    x  2.675 .. 5.125   y  0.10 ..  2.925
#   S3  small room    x  5.275 .. 7.725   y  0.10 ..  2.925
#   S4  small room    x  7.875 .. 10.90   y  0.10 ..  2.925
#   C1  corridor      x  0.10 ..  9.20    y  3.075 .. 4.725   (first corridor, west-east)
#         pilasters 0.3 x 0.2 on its walls: x 2.45..2.75 and 7.65..7.95 at y 3.075..3.275,
#         x 4.45..4.75 at y 4.525..4.725  (narrowest clear width 1.25 m, centre line y = 3.90)
#   bend  C1 -> C2    x  9.20 .. 10.90    y  3.075 .. 4.80    outer corner is a curved wall:
#         arc centre (9.20, 4.80), clear radius 1.725 (keep within ~1.2 of that centre)
#   C2  corridor      x  9.275 .. 10.90   y  4.80 ..  10.70   (second corridor, to the big room;
#                                                           west face x = 9.30 for y > 9.0)
#   M1  medium room   x  0.10 ..  4.525   y  4.875 .. 8.90    NW corner is a curved wall:
#         arc centre (0.00, 9.00), clear radius 1.125 (points farther than that from it are blocked)
#   M2  medium room   x  4.675 .. 9.125   y  4.875 .. 8.90    square column 0.4 x 0.4 at (6.90, 7.40)
#   B   big room      x 11.10 .. 15.90    y  5.075 .. 11.90   (about 5 m x 7 m)
#         round columns r = 0.2 at (13.50, 7.00) and (13.50, 9.40)
#         staircase (ground floor only) x 11.90 .. 15.80, y 10.90 .. 11.90, rising east, 15 steps
#         of 0.2 m: step k covers x 11.90 + 0.26 k .. 11.90 + 0.26 (k + 1), top at 0.2 (k + 1)
#         three windows in the east wall x = 16 (ground floor only), sill 0.7, head 2.3:
#         y 5.25..6.75, 7.05..8.55, 8.85..10.35
#         upper floor: stairwell hole in the slab over the staircase
#   E1  small room    x 11.10 .. 15.90    y  2.10 ..  4.925   (opens from the big room)
#
# Doors (centre x, y on the wall's centre line; wall thickness in brackets):
#   entrance (0.00, 3.90)  outside <-> C1   [0.20, ground floor only]
#   (1.30, 3.00)  C1 <-> S1     (3.90, 3.00)  C1 <-> S2     (6.50, 3.00)  C1 <-> S3
#   (8.60, 3.00)  C1 <-> S4     [0.15 each]
#   (2.30, 4.80)  C1 <-> M1     (6.90, 4.80)  C1 <-> M2     (4.60, 6.90)  M1 <-> M2   [0.15]
#   (11.00, 9.60) C2 <-> B      [0.20]
#   (13.50, 5.00) B  <-> E1     [0.15]
# A flight at 1.0 - 1.4 m through the door centres, along corridor centre lines (C1 y = 3.90,
# C2 x = 10.09) and through room middles keeps >= 0.5 m from every surface (doors leave 0.6 m).
# Checked route through every ground-floor room (x, y; straight legs; 88 m; min clearance 0.59 m
# at z = 1.0, 1.2 and 1.4; tests/world/test_builtins.py keeps it true):
#   (1.0,3.9) (1.3,3.9) (1.3,1.5) (1.3,3.9) (3.9,3.9) (3.9,1.5) (3.9,3.9) (6.5,3.9) (6.5,1.5)
#   (6.5,3.9) (8.6,3.9) (8.6,1.5) (8.6,3.9) (6.9,3.9) (6.9,6.0) (5.6,6.9) (3.6,6.9) (2.3,6.0)
#   (2.3,3.9) (8.6,3.9) (9.9,4.3) (10.1,5.5) (10.1,9.6) (12.2,9.6) (12.2,6.0) (13.5,6.0) (13.5,3.5)
#   (13.5,6.0) (14.8,6.0) (14.8,10.2) (12.2,10.2) (12.2,9.6) (10.1,9.6) (10.1,5.5) (9.9,4.3)
#   (8.6,3.9) (1.0,3.9)
name: thesis-a
description: Two-storey test building of thesis section 3.3.3 (Figure 3.7)
footprint_xy: [[-0.1, -0.1], [11.1, -0.1], [11.1, 1.9], [16.1, 1.9], [16.1, 12.1], [10.9, 12.1],
               [10.9, 10.9], [9.1, 10.9], [9.1, 9.1], [-0.1, 9.1]]
floors:
  - name: ground
    elevation_m: 0.0
    storey_height_m: 3.0
    slab_thickness_m: 0.2
    has_ceiling: true
    walls:
      # outer walls (0.2 m)
      - &south_outer {points_xy: [[0, 0], [11, 0]], thickness_m: 0.2}
      - &east_of_s4 {points_xy: [[11, 0], [11, 2], [16, 2]], thickness_m: 0.2}
      - points_xy: [[16, 2], [16, 12]]
        thickness_m: 0.2
        windows:
          - {at_m: 4.0, width_m: 1.5, sill_m: 0.7, head_m: 2.3}
          - {at_m: 5.8, width_m: 1.5, sill_m: 0.7, head_m: 2.3}
          - {at_m: 7.6, width_m: 1.5, sill_m: 0.7, head_m: 2.3}
      - &north_of_big {points_xy: [[16, 12], [11, 12]], thickness_m: 0.2}
      - &c2_end {points_xy: [[11, 10.8], [9.2, 10.8]], thickness_m: 0.2}
      - points_xy: [[9.2, 10.8], [9.2, 9.0], [0, 9.0], [0, 0]]
        thickness_m: 0.2
        doors: [{at_m: 16.1, width_m: 1.2}]          # entrance at (0, 3.9)
      # wall x = 11 from E1 to the north end: C2 | B, door C2 -> B at y = 9.6
      - &big_west {points_xy: [[11, 2], [11, 12]], thickness_m: 0.2, doors: [{at_m: 7.6, width_m: 1.2}]}
      # inner walls (0.15 m)
      - &c1_south
        points_xy: [[0, 3], [11, 3]]
        thickness_m: 0.15
        doors: [{at_m: 1.3, width_m: 1.2}, {at_m: 3.9, width_m: 1.2}, {at_m: 6.5, width_m: 1.2}, {at_m: 8.6, width_m: 1.2}]
      - &c1_north
        points_xy: [[0, 4.8], [9.2, 4.8]]
        thickness_m: 0.15
        doors: [{at_m: 2.3, width_m: 1.2}, {at_m: 6.9, width_m: 1.2}]
      - &s12 {points_xy: [[2.6, 0], [2.6, 3]], thickness_m: 0.15}
      - &s23 {points_xy: [[5.2, 0], [5.2, 3]], thickness_m: 0.15}
      - &s34 {points_xy: [[7.8, 0], [7.8, 3]], thickness_m: 0.15}
      - &m12 {points_xy: [[4.6, 4.8], [4.6, 9.0]], thickness_m: 0.15, doors: [{at_m: 2.1, width_m: 1.2}]}
      - &c2_west {points_xy: [[9.2, 4.8], [9.2, 9.0]], thickness_m: 0.15}
      - &big_south {points_xy: [[11, 5], [16, 5]], thickness_m: 0.15, doors: [{at_m: 2.5, width_m: 1.2}]}
    arc_walls:
      - &m1_corner {centre_xy: [0, 9.0], radius_m: 1.2, start_deg: -90, end_deg: 0, thickness_m: 0.15}
      - &bend {centre_xy: [9.2, 4.8], radius_m: 1.8, start_deg: -90, end_deg: 0, thickness_m: 0.15}
    round_columns:
      - &col_b1 {centre_xy: [13.5, 7.0], radius_m: 0.2}
      - &col_b2 {centre_xy: [13.5, 9.4], radius_m: 0.2}
    square_columns:
      - &col_m2 {centre_xy: [6.9, 7.4], width_m: 0.4}
      - &pil_1 {centre_xy: [2.6, 3.175], width_m: 0.3, depth_m: 0.2}
      - &pil_2 {centre_xy: [7.8, 3.175], width_m: 0.3, depth_m: 0.2}
      - &pil_3 {centre_xy: [4.6, 4.625], width_m: 0.3, depth_m: 0.2}
    stairs:
      - {start_xy: [11.9, 11.4], direction_deg: 0, width_m: 1.0, steps: 15, rise_m: 0.2, run_m: 0.26}
  - name: first
    elevation_m: 3.0
    storey_height_m: 3.0
    slab_thickness_m: 0.2
    has_ceiling: false
    slab_holes_xy:
      - [[11.9, 10.9], [15.8, 10.9], [15.8, 11.9], [11.9, 11.9]]   # stairwell
    walls:
      - *south_outer
      - *east_of_s4
      - {points_xy: [[16, 2], [16, 12]], thickness_m: 0.2}
      - *north_of_big
      - *c2_end
      - {points_xy: [[9.2, 10.8], [9.2, 9.0], [0, 9.0], [0, 0]], thickness_m: 0.2}
      - *big_west
      - *c1_south
      - *c1_north
      - *s12
      - *s23
      - *s34
      - *m12
      - *c2_west
      - *big_south
    arc_walls: [*m1_corner, *bend]
    round_columns: [*col_b1, *col_b2]
    square_columns: [*col_m2, *pil_1, *pil_2, *pil_3]
