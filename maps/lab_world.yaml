# navlab default lab: a 12 m x 8 m university robotics lab (plan: shared/reference/p3dx.md §5).
# Metres, map frame; the origin is the room's south-west inner corner, x east, y north.
# Every gap between walls and furniture is either closed or at least 0.9 m wide
# (P3DX footprint about 0.51 m x 0.40 m). Read by core.sim.world.load_world;
# maps/make_lab_map.py turns it into maps/lab.yaml + maps/lab.pgm.
name: robotics_lab
description: >-
  Robotics lab, 12 x 8 m: main door south, emergency door west, store room in the NE corner,
  perimeter bench north, tall cabinets east, a column, six tables in two rows of three.
frame_id: map
start_pose: {x: 1.45, y: 1.0, yaw_deg: 90.0}   # just inside the main door, facing north

objects:
  # --- walls: centre lines 0.05 m outside the inner faces, 0.1 m thick --------------------
  - kind: wall
    name: outer_wall
    points: [[-0.05, -0.05], [12.05, -0.05], [12.05, 8.05], [-0.05, 8.05]]
    closed: true
    thickness: 0.1
    height: 2.8
    color: "#e3ded3"
  - kind: door
    name: main_door            # south wall, x 1.0 .. 1.9, to the corridor
    center: [1.45, -0.05]
    width: 0.9
    height: 2.1
    color: "#7d5f3f"
  - kind: door
    name: emergency_door       # west wall, y 6.0 .. 6.9
    center: [-0.05, 6.45]
    width: 0.9
    height: 2.1
    color: "#b03a2e"
  - kind: wall
    name: store_room_wall      # store room inside x 9.0 .. 12.0, y 4.5 .. 8.0 (3 m x 3.5 m)
    points: [[8.95, 8.0], [8.95, 4.45], [12.0, 4.45]]
    thickness: 0.1
    height: 2.8
    color: "#e3ded3"
  - kind: door
    name: store_room_door      # store room south wall, x 10.3 .. 11.2
    center: [10.75, 4.45]
    width: 0.9
    height: 2.1
    color: "#7d5f3f"

  # --- fixed furniture --------------------------------------------------------------------
  - kind: bench
    name: north_bench          # perimeter bench with closed cabinets, 8 m x 0.75 m, x 0.9 .. 8.9
    center: [4.9, 7.625]
    size: [8.0, 0.75]
    height: 0.9
    color: "#6f8796"
  - kind: cabinet
    name: east_cabinets        # tall cabinets on the east wall, 3 m x 0.5 m, y 0 .. 3
    center: [11.75, 1.5]
    size: [0.5, 3.0]
    height: 2.1
    color: "#9ba7b0"
  - kind: column
    name: column
    center: [9.7, 2.2]
    size: [0.4, 0.4]
    height: 2.8
    color: "#bdb6aa"
  - kind: shelf
    name: store_shelf_east     # store-room shelving along its east wall
    center: [11.75, 6.0]
    size: [0.5, 3.0]
    height: 2.0
    color: "#8c7b62"
  - kind: shelf
    name: store_shelf_north    # and along its north wall, wall to wall
    center: [10.5, 7.75]
    size: [3.0, 0.5]
    height: 2.0
    color: "#8c7b62"

  # --- six 1.6 m x 0.8 m tables, two rows of three: 1.1 m between tables, 1.5 m aisle ---------
  - {kind: table, name: table_a1, center: [1.75, 2.4], size: [1.6, 0.8], height: 0.75, color: "#cdb891"}
  - {kind: table, name: table_a2, center: [4.45, 2.4], size: [1.6, 0.8], height: 0.75, color: "#cdb891"}
  - {kind: table, name: table_a3, center: [7.15, 2.4], size: [1.6, 0.8], height: 0.75, color: "#cdb891"}
  - {kind: table, name: table_b1, center: [1.75, 4.7], size: [1.6, 0.8], height: 0.75, color: "#cdb891"}
  - {kind: table, name: table_b2, center: [4.45, 4.7], size: [1.6, 0.8], height: 0.75, color: "#cdb891"}
  - {kind: table, name: table_b3, center: [7.15, 4.7], size: [1.6, 0.8], height: 0.75, color: "#cdb891"}

# --- people walking closed loops (the last waypoint joins the first) -------------------------
people:
  - name: student              # round table row B: centre aisle, east gap, north corridor
    waypoints: [[0.5, 3.55], [8.4, 3.55], [8.4, 6.2], [0.5, 6.2]]
    speed: 0.8
    color: "#3d6fc4"
  - name: technician           # north corridor to the store room and back
    waypoints: [[2.0, 6.6], [8.4, 6.6], [8.4, 3.9], [10.75, 3.9], [10.75, 6.2],
                [10.7, 3.85], [8.45, 3.85], [8.45, 6.65]]
    speed: 1.0
    color: "#d08a2c"
  - name: visitor              # slowly through the gaps between the tables
    waypoints: [[3.1, 0.7], [3.1, 6.7], [6.0, 6.7], [6.0, 0.7]]
    speed: 0.6
    color: "#4f9a5a"
