# A small bowl taken from above on a 0.45 m coffee table, with a chair beside it.
name: bowl_coffee_table
furniture:
  model: coffee_table.sdf        # 1.0 x 0.6 m, 0.45 m high
  support_frame: coffee_table_top
object:
  model: bowl.sdf                # 7 cm across, 6 cm tall
grasps:
  # A top grasp, the jaws across the bowl at 4 yaws over half a turn (the gripper is symmetric,
  # so these are all of them every 45 degrees), the TCP 4.5 cm above the bowl's bottom.
  - {kind: top, count: 4, yaw_range: [0, 180], height: 0.045, standoff: 0.10}
region: {x: [-0.5, 0.5], y: [-0.3, 0.3]}
obstacles:
  # A chair beside the table's right end, facing it (its back away from the table).
  - {name: chair, model: chair.sdf, pose: {x: 0.85, y: -0.05, yaw: -1.5707963}}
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
