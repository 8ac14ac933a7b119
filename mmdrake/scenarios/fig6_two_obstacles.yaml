# Paper figure 6 (Simulation 3): two obstacles along the way, constant damping.
name: fig6_two_obstacles
description: "Cameron et al. 1993, figure 6: two obstacles, constant damping"
start: {base_x: 0.8, base_y: 4.2, steer: 0.0, waist: -0.6, shoulder: 0.1, elbow: 0.2, wrist_tilt: 0.2}
goal: [4.2, 0.8, 0.5]
obstacles:
  - name: pillar
    shape: !Cylinder {radius: 0.3, length: 1.2}
    position: [2.0, 3.1, 0.6]
  - name: crate
    shape: !Box {size: [0.5, 0.5, 1.0]}
    position: [3.2, 1.9, 0.5]
room: {size: [5.0, 5.0]}
duration: 30.0
control_period: 0.01
method: paper  # the paper's method exactly as published: no extension, no pilot
controller:
  # The paper gives no threshold or gain; these are the estimates its runs use.
  avoid_obstacles: {gain: 3.0, influence: 0.3}
