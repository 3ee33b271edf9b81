# The free-heading scenario (beyond the paper): the cup 40 cm in from the robot-side edge,
# beyond what the right arm reaches while the base faces the cup.
table: {x: 0.0, y: 0.0, yaw: 0.0}
cup: {x: 0.0, y: 0.0}
robot_start: {x: 0.0, y: -1.5, theta: 1.5707963}
