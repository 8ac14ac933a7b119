# Paper figure 4 (Simulation 1): movement with no obstacles, constant damping.
# The robot starts in the upper left of the room with the arm raised and moves to
# a goal in the lower right at a height a gripper would pick from.
name: fig4_no_obstacles
description: "Cameron et al. 1993, figure 4: no obstacles, constant damping"
start: {base_x: 0.8, base_y: 4.2, steer: 0.0, waist: -0.6, shoulder: 0.1, elbow: 0.2, wrist_tilt: 0.2}
goal: [4.2, 0.8, 0.5]
room: {size: [5.0, 5.0]}
duration: 30.0
control_period: 0.01
method: paper  # the paper's method exactly as published: no extension, no pilot
controller:
  # The paper gives no threshold or gain; these are the estimates its runs use.
  avoid_obstacles: {gain: 3.0, influence: 0.3}
