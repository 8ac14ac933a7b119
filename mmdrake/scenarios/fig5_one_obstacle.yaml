# Paper figure 5 (Simulation 2): the run of figure 4 with one obstacle near the
# straight path, at arm height too, so the base and the arm are both repelled.
name: fig5_one_obstacle
description: "Cameron et al. 1993, figure 5: one obstacle, constant damping"
start: {base_x: 0.8, base_y: 4.2, steer: 0.0, waist: -0.6, shoulder: 0.1, elbow: 0.2, wrist_tilt: 0.2}
goal: [4.2, 0.8, 0.5]
obstacles:
  - name: pillar
    shape: !Cylinder {radius: 0.3, length: 1.2}
    position: [2.4, 2.6, 0.6]
room: {size: [5.0, 5.0]}
duration: 30.0
control_period: 0.01
method: paper  # the paper's method exactly as published: no extension, no pilot
controller:
  # The paper gives no threshold or gain; these are the estimates its runs use.
  avoid_obstacles: {gain: 3.0, influence: 0.3}
