# warehouse-d: a second building no default was chosen on (made after the closures' weak-direction
# change, to check it beyond office-c). A 20 m x 14 m hall: two 13 m shelf rows (1 m deep, full
# height) make a 3 m south aisle and a 2.5 m middle aisle; north of them a 6.5 m open area with four
# round pillars, wider than the 2.75 m reach; a 4 m x 4 m office in the north-east corner with a
# 1.2 m door.
#   tofslam pipeline --world benchmarks/worlds/warehouse-d.yaml --mission benchmarks/worlds/warehouse-d.csv \
#       --model physical --out runs/warehouse-d
name: warehouse-d
description: unseen test building - shelf aisles, an open area with pillars, an office
footprint_xy: [[-0.1, -0.1], [20.1, -0.1], [20.1, 14.1], [-0.1, 14.1]]
floors:
  - name: ground
    elevation_m: 0.0
    storey_height_m: 3.5
    slab_thickness_m: 0.2
    has_ceiling: true
    walls:
      - points_xy: [[0, 0], [20, 0], [20, 14], [0, 14]]
        closed: true
        thickness_m: 0.2
      - {points_xy: [[3, 3.5], [16, 3.5]], thickness_m: 1.0}
      - {points_xy: [[3, 7.0], [16, 7.0]], thickness_m: 1.0}
      - points_xy: [[16, 14], [16, 10], [20, 10]]
        thickness_m: 0.15
        doors: [{at_m: 6.0, width_m: 1.2}]
    round_columns:
      - {centre_xy: [5.0, 10.5], radius_m: 0.25}
      - {centre_xy: [9.0, 10.5], radius_m: 0.25}
      - {centre_xy: [13.0, 10.5], radius_m: 0.25}
      - {centre_xy: [9.0, 12.0], radius_m: 0.25}
