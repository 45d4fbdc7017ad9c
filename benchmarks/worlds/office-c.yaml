# office-c: a building neither study flies, for checking the SLAM beyond thesis-a/b.
# A 24 m x 9 m storey: a 2 m corridor (y 3.5 .. 5.5) the length of the building, four rooms south
# of it (6 m wide, doors at x = 3, 9, 15, 21) and three north (8 m wide, doors at x = 4, 12, 20;
# the flight enters the two through x = 12 and x = 20), a square column in the north-west room. The
# corridor is 24 m long: a ring of VL53L1X sees its side walls only, so its length must come
# from the door jambs and the IMU.
#   tofslam pipeline --world benchmarks/worlds/office-c.yaml --mission benchmarks/worlds/office-c.csv \
#       --model thesis --out runs/office-c        (and --model physical)
name: office-c
description: unseen test building - a 24 m corridor with eight rooms
footprint_xy: [[-0.1, -0.1], [24.1, -0.1], [24.1, 9.1], [-0.1, 9.1]]
floors:
  - name: ground
    elevation_m: 0.0
    storey_height_m: 3.0
    slab_thickness_m: 0.2
    has_ceiling: true
    walls:
      - points_xy: [[0, 0], [24, 0], [24, 9], [0, 9]]
        closed: true
        thickness_m: 0.2
      - points_xy: [[0, 3.5], [24, 3.5]]
        thickness_m: 0.15
        doors: [{at_m: 3.0, width_m: 1.2}, {at_m: 9.0, width_m: 1.2}, {at_m: 15.0, width_m: 1.2}, {at_m: 21.0, width_m: 1.2}]
      - points_xy: [[0, 5.5], [24, 5.5]]
        thickness_m: 0.15
        doors: [{at_m: 4.0, width_m: 1.2}, {at_m: 12.0, width_m: 1.2}, {at_m: 20.0, width_m: 1.2}]
      - {points_xy: [[6, 0], [6, 3.5]], thickness_m: 0.15}
      - {points_xy: [[12, 0], [12, 3.5]], thickness_m: 0.15}
      - {points_xy: [[18, 0], [18, 3.5]], thickness_m: 0.15}
      - {points_xy: [[8, 5.5], [8, 9]], thickness_m: 0.15}
      - {points_xy: [[16, 5.5], [16, 9]], thickness_m: 0.15}
    square_columns:
      - {centre_xy: [4.0, 7.2], width_m: 0.6}
