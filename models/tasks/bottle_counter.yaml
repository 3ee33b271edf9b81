# A bottle grasped from the side at 8 yaws on a 0.9 m kitchen counter standing against a wall.
name: bottle_counter
furniture:
  model: counter.sdf             # 1.2 x 0.6 m, 0.9 m high (a path relative to this file)
  support_frame: counter_top
object:
  model: bottle.sdf              # 6 cm across, 22 cm tall
grasps:
  # Side grasps at 8 approach yaws around the bottle's axis (it is round: any yaw will do), the
  # TCP 10 cm above the bottle's bottom; those towards the wall are left to IK to refuse.
  - {kind: side, count: 8, yaw_range: [0, 360], height: 0.10, standoff: 0.10}
region: {x: [-0.6, 0.6], y: [-0.3, 0.3]}
obstacles:
  # The wall behind the counter, in the counter's floor frame (it moves with the counter).
  - {name: wall, model: wall.sdf, pose: {x: 0.0, y: 0.35, yaw: 0.0}}
# 12 training positions: 10, 20 and 30 cm from the front edge.
# Table II's positions, off the training grid.
test_positions: [[-0.2, -0.15], [0.0, -0.1], [0.2, -0.05]]
object_at: [0.0, -0.1]   # 20 cm from the front edge
positions:
  - [-0.3, -0.2]
  - [-0.1, -0.2]
  - [0.1, -0.2]
  - [0.3, -0.2]
  - [-0.3, -0.1]
  - [-0.1, -0.1]
  - [0.1, -0.1]
  - [0.3, -0.1]
  - [-0.3, 0.0]
  - [-0.1, 0.0]
  - [0.1, 0.0]
  - [0.3, 0.0]
