# The paper's task: a cup grasped from the side on a kitchen table (§V). Its trials keep the ids
# they had before tasks existed (a trial spec names this task by leaving `task` out).
name: cup
furniture:
  model: package://arplace/table.sdf   # 1.2 x 0.8 m top, 0.75 m high
  support_frame: table_top             # S: the top's centre; -y is the robot-side edge
object:
  model: package://arplace/cup.sdf     # 7 cm across, 10 cm tall; O at the centre of its bottom
grasps:
  # A horizontal side grasp approaching along +y of S (perpendicular to the front edge), the TCP
  # 5 cm above the cup's bottom, the pre-grasp 10 cm back along the approach.
  - {kind: side, count: 1, yaw_range: [90, 90], height: 0.05, standoff: 0.10}
region: {x: [-0.6, 0.6], y: [-0.4, 0.4]}   # the whole table top
# Table II's cups, off the training grid (§VII).
test_positions: [[-0.2, -0.25], [0.0, -0.2], [0.2, -0.15]]
object_at: [0.0, -0.2]                      # 20 cm from the front edge
# The 12 training cup positions (Fig. 11): x = -0.3 ... 0.3 by 0.1, 0.2, 0.3 m from the front edge.
positions:
  - [-0.3, -0.3]
  - [-0.1, -0.3]
  - [0.1, -0.3]
  - [0.3, -0.3]
  - [-0.3, -0.2]
  - [-0.1, -0.2]
  - [0.1, -0.2]
  - [0.3, -0.2]
  - [-0.3, -0.1]
  - [-0.1, -0.1]
  - [0.1, -0.1]
  - [0.3, -0.1]
