# The second robot, different from the B21 on purpose: a rectangular omnidirectional base
# (Clearpath Ridgeback class, models/ridgeback.urdf) with a camera mast, carrying one 7-DOF
# arm with no closed-form IK (Franka Emika Panda class, models/panda_arm.urdf) and a
# parallel-jaw hand. Two model files, mounted by this description's directives alone.
name: ridgeback_panda
# Drake model directives: the base, the arm, and the arm's base link welded to the mount.
directives:
  - add_model: {name: ridgeback, file: package://arplace/ridgeback.urdf}
  - add_model: {name: panda, file: package://arplace/panda_arm.urdf}
  - add_weld: {parent: ridgeback::arm_mount, child: panda::panda_link0}
base:
  joints: [base_x, base_y, base_theta]
  frame: base
  footprint: {kind: rectangle, size: [0.96, 0.793]}
  speed: 0.4
  turn_speed: 0.8
arms:
  - name: arm
    model: panda
    joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
    mount_frame: panda_link0
    tcp_frame: panda_tcp
    tuck: [0.0, -1.65, 0.0, -2.65, 0.0, 0.9, 0.785]
    ik: numeric
    speed: 0.8
    gripper:
      finger_joints: [panda_finger_joint1, panda_finger_joint2]
      open: 0.04
      closed: 0.0
      # The pads: 6.5 cm long, their centre 1.25 cm behind the TCP along the approach.
      pad_half_length: 0.0325
      pad_center: -0.0125
      friction: 0.8
camera_frame: camera
# No exploration rectangle: it comes from the arm's reach (arplace_drake.robot.exploration_box).
