# Beyond the paper (issue 7): the goal behind a U-shaped pocket whose mouth faces the
# robot. The paper's method drives into the pocket and stops; with the reactive
# default controller (the pilot's timed motion at the start switched off:
# `plan_first: false`) the pilot sees the stall, asks its navigator for a route on
# the obstacle map, hands the waypoints to the move-to-waypoint schema until the
# base is within the arm's reach, and the reactive layer finishes the reach.
# scenarios/pilot_timed.yaml is the same pocket with every default.
name: pilot_pocket
description: "The pilot's planned route out of a U-shaped pocket (paper section 6)"
start: {base_x: 1.0, base_y: 2.5, steer: 0.0, waist: -0.6, shoulder: 0.1, elbow: 0.2, wrist_tilt: 0.2}
goal: [4.3, 2.5, 0.6]
obstacles:
  - name: back
    shape: !Box {size: [0.2, 2.0, 1.0]}
    position: [3.4, 2.5, 0.5]
  - name: left
    shape: !Box {size: [1.6, 0.2, 1.0]}
    position: [2.6, 3.4, 0.5]
  - name: right
    shape: !Box {size: [1.6, 0.2, 1.0]}
    position: [2.6, 1.6, 0.5]
room: {size: [5.0, 5.0]}
duration: 40.0
control_period: 0.01
method: default  # every beyond-the-paper part on, the pilot included
pilot: {plan_first: false}  # no timed motion before the start: a route after the stall
