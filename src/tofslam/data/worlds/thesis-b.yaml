# thesis-b: the second test building of thesis section 4.4 (Figure 4.48): small rooms off a
# corridor on the right, two medium rooms at the top, and a big open room far wider than twice
# the 2.75 m sensor range, entered through two bays separated by a wall (Figure 4.51).
# One storey (floor 0, z = 0) with a ceiling; clear height 2.8 m (slabs 0.2 m).
# Outer walls 0.2 m, inner walls 0.15 m, doors 1.2 m wide x 2.1 m high.
#
# Rooms (clear interior, map frame x/y in metres):
#   K   corridor      x 12.075 .. 13.725  y  0.10 .. 16.40   (south-north, centre line x = 12.90)
#   R1  small room    x 13.875 .. 16.90   y  0.10 ..  2.925
#   R2  small room    x 13.875 .. 16.90   y  3.075 .. 5.925
#   R3  small room    x 13.875 .. 16.90   y  6.075 .. 8.925
#   R4  small room    x 13.875 .. 16.90   y  9.075 .. 11.925
#   T1  medium room   x  8.10 .. 11.925   y 12.075 .. 16.40
#   T2  medium room   x 13.875 .. 16.90   y 12.075 .. 16.40   NE corner is a curved wall:
#         arc centre (17.00, 16.50), clear radius 0.925 (points farther than that from it are blocked)
#   BR  big open room x  0.10 .. 11.925   y  0.10 .. 11.90   (about 11.8 m x 11.8 m)
#         bay A  x 8.075 .. 11.925, y 8.50 .. 11.925 (between the wall x = 8 and the corridor wall)
#         bay B  x 4.075 .. 7.925,  y 8.50 .. 11.90  (between the walls x = 4 and x = 8)
#         the bay walls x = 4 and x = 8 (0.15 m) run from the north wall down to y = 8.425
#         open space y 0.10 .. 8.425 (and x 0.10 .. 3.925 up to y 11.90)
#         round column r = 0.3 at (6.00, 4.50); square column 0.5 x 0.5 at (9.50, 5.50)
#         SW corner is a curved wall: arc centre (2.00, 2.00), clear radius 1.925
#
# Doors (centre x, y on the wall's centre line; wall thickness in brackets):
#   entrance (12.90, 0.00) outside <-> K   [0.20]
#   (13.80, 1.50) K <-> R1   (13.80, 4.50) K <-> R2   (13.80, 7.50) K <-> R3   (13.80, 10.50) K <-> R4
#   (12.00, 14.25) K <-> T1  (13.80, 14.25) K <-> T2
#   (12.00, 10.25) K <-> BR bay A            (12.00, 4.00)  K <-> BR open space   [0.15 each]
# A flight at 1.0 - 1.4 m through the door centres, along the corridor centre line and through
# room middles keeps >= 0.5 m from every surface (doors leave 0.6 m).
# Checked route through every room (x, y; straight legs; 91 m; min clearance 0.60 m at z = 1.0,
# 1.2 and 1.4; tests/world/test_builtins.py keeps it true):
#   (12.9,1.0) (12.9,1.5) (15.3,1.5) (12.9,1.5) (12.9,4.5) (15.3,4.5) (12.9,4.5) (12.9,7.5)
#   (15.3,7.5) (12.9,7.5) (12.9,10.5) (15.3,10.5) (12.9,10.5) (12.9,14.25) (15.3,14.25)
#   (12.9,14.25) (10.0,14.25) (12.9,14.25) (12.9,10.25) (10.0,10.25) (10.0,7.6) (6.0,7.6)
#   (6.0,10.2) (6.0,7.6) (2.5,7.6) (2.5,10.5) (2.5,6.5) (2.5,2.5) (6.0,2.0) (10.5,2.5) (10.5,4.0)
#   (12.9,4.0) (12.9,1.0)
name: thesis-b
description: Second test building of thesis section 4.4 (Figure 4.48)
footprint_xy: [[-0.1, -0.1], [17.1, -0.1], [17.1, 16.6], [7.9, 16.6], [7.9, 12.1], [-0.1, 12.1]]
floors:
  - name: ground
    elevation_m: 0.0
    storey_height_m: 3.0
    slab_thickness_m: 0.2
    has_ceiling: true
    walls:
      # outer walls (0.2 m), entrance at (12.9, 0)
      - points_xy: [[0, 0], [17, 0], [17, 16.5], [8, 16.5], [8, 12], [0, 12]]
        closed: true
        thickness_m: 0.2
        doors: [{at_m: 12.9, width_m: 1.2}]
      # corridor K
      - points_xy: [[12, 0], [12, 16.5]]
        thickness_m: 0.15
        doors: [{at_m: 4.0, width_m: 1.2}, {at_m: 10.25, width_m: 1.2}, {at_m: 14.25, width_m: 1.2}]
      - points_xy: [[13.8, 0], [13.8, 16.5]]
        thickness_m: 0.15
        doors: [{at_m: 1.5, width_m: 1.2}, {at_m: 4.5, width_m: 1.2}, {at_m: 7.5, width_m: 1.2},
                {at_m: 10.5, width_m: 1.2}, {at_m: 14.25, width_m: 1.2}]
      # small rooms R1..R4 and T2
      - {points_xy: [[13.8, 3], [17, 3]], thickness_m: 0.15}
      - {points_xy: [[13.8, 6], [17, 6]], thickness_m: 0.15}
      - {points_xy: [[13.8, 9], [17, 9]], thickness_m: 0.15}
      - {points_xy: [[13.8, 12], [17, 12]], thickness_m: 0.15}
      # T1 south wall (over bay A)
      - {points_xy: [[8, 12], [12, 12]], thickness_m: 0.15}
      # the walls between and beside the two bays of the big room
      - {points_xy: [[8, 12], [8, 8.5]], thickness_m: 0.15}
      - {points_xy: [[4, 12], [4, 8.5]], thickness_m: 0.15}
    arc_walls:
      - {centre_xy: [2.0, 2.0], radius_m: 2.0, start_deg: 180, end_deg: 270, thickness_m: 0.15}
      - {centre_xy: [17.0, 16.5], radius_m: 1.0, start_deg: 180, end_deg: 270, thickness_m: 0.15}
    round_columns:
      - {centre_xy: [6.0, 4.5], radius_m: 0.3}
    square_columns:
      - {centre_xy: [9.5, 5.5], width_m: 0.5}
