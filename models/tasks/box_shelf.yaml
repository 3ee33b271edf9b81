# A box on a shelf whose second board is 0.35 m above it: the hand must come in low.
name: box_shelf
furniture:
  model: shelf.sdf               # board 0.8 m high, 1.0 x 0.4 m; the next board 0.35 m above
  support_frame: shelf_board
object:
  model: box.sdf                 # 6 x 6 cm, 15 cm tall
grasps:
  # A side grasp from the front, across the box's 6 cm faces, 7 cm above its bottom; the
  # pre-grasp only 8 cm back (there is little room above).
  - {kind: side, count: 1, yaw_range: [90, 90], height: 0.07, standoff: 0.08}
region: {x: [-0.5, 0.5], y: [-0.2, 0.18]}
# Table II's positions, off the training grid.
test_positions: [[-0.2, -0.125], [0.0, -0.1], [0.2, -0.075]]
object_at: [0.0, -0.1]   # 10 cm from the front edge
positions:
  - [-0.3, -0.15]
  - [-0.1, -0.15]
  - [0.1, -0.15]
  - [0.3, -0.15]
  - [-0.3, -0.1]
  - [-0.1, -0.1]
  - [0.1, -0.1]
  - [0.3, -0.1]
  - [-0.3, -0.05]
  - [-0.1, -0.05]
  - [0.1, -0.05]
  - [0.3, -0.05]
