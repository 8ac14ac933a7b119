# Paper figure 7 (Simulation 4): the run of figure 4 with distance-dependent
# damping (figure 2): far from the goal the base moves and the arm holds its
# shape; as the base arrives its damping rises and the arm's falls, so the arm
# preshapes on the way in and finishes as the base stops.
name: fig7_distance_damping
description: "Cameron et al. 1993, figure 7: distance-dependent damping, no obstacles"
start: {base_x: 0.8, base_y: 4.2, steer: 0.0, waist: -0.6, shoulder: 0.15, elbow: 0.3, wrist_tilt: 0.3}
goal: [4.2, 0.8, 0.5]
room: {size: [5.0, 5.0]}
duration: 30.0
control_period: 0.01
controller:
  damping:
    steer: {distances: [0.5, 2.0], values: [10.0, 1.0]}
    drive: {distances: [0.5, 2.0], values: [10.0, 1.0]}
    waist: {distances: [0.5, 2.0], values: [1.0, 10.0]}
    shoulder: {distances: [0.5, 2.0], values: [1.0, 10.0]}
    elbow: {distances: [0.5, 2.0], values: [1.0, 10.0]}
    wrist_tilt: {distances: [0.5, 2.0], values: [1.0, 10.0]}
    wrist_twist: {distances: [0.5, 2.0], values: [1.0, 10.0]}
