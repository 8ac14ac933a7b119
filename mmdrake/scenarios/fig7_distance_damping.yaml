# Paper figure 7 (Simulation 4): the run of figure 4 with distance-dependent
# damping (figure 2): far from the goal the base moves and the arm holds its
# shape; as the base arrives its damping rises and the arm's falls, so the arm
# preshapes on the way in and finishes as the base stops.
name: fig7_distance_damping
description: "Cameron et al. 1993, figure 7: distance-dependent damping, no obstacles"
start: {base_x: 0.8, base_y: 4.2, steer: 0.0, waist: -0.6, shoulder: 0.1, elbow: 0.2, wrist_tilt: 0.2}
goal: [4.2, 0.8, 0.5]
room: {size: [5.0, 5.0]}
duration: 30.0
control_period: 0.01
method: paper  # the paper's method exactly as published: no extension, no pilot
controller:
  # The paper gives no threshold or gain; these are the estimates its runs use.
  avoid_obstacles: {gain: 3.0, influence: 0.3}
  damping:
    # Figure 2's shape: base damping rises 5x from 1.2 m to 0.3 m from the goal,
    # arm damping falls 20x from 1.6 m to 0.4 m.
    steer: {distances: [0.3, 1.2], values: [5.0, 1.0]}
    drive: {distances: [0.3, 1.2], values: [5.0, 1.0]}
    waist: {distances: [0.4, 1.6], values: [0.5, 10.0]}
    shoulder: {distances: [0.4, 1.6], values: [0.5, 10.0]}
    elbow: {distances: [0.4, 1.6], values: [0.5, 10.0]}
    wrist_tilt: {distances: [0.4, 1.6], values: [0.5, 10.0]}
    wrist_twist: {distances: [0.4, 1.6], values: [0.5, 10.0]}
