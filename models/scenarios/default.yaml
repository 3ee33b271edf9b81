# The default kitchen scene: the table at the origin with its long edge along x, the
# robot-side edge at y = -0.4 m; the cup 20 cm in from that edge; the robot 1.5 m away.
table: {x: 0.0, y: 0.0, yaw: 0.0}
cup: {x: 0.0, y: -0.2}
robot_start: {x: 0.0, y: -1.5, theta: 1.5707963}
