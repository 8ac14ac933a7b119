# Beyond the paper (issue 7): the pocket of scenarios/pilot_pocket.yaml with every
# default. Before the start the pilot plans a timed motion of the base with the
# synchro-drive's limits (drive along the wheels, either way, at most 1.22 m/s,
# steering at most 75 deg/s), round the pocket to within the arm's reach of the
# goal, and drives the base along it while the schemas reach the arm out; the
# recording draws the planned motion on the floor.
name: pilot_timed
description: "The pilot's timed motion of the base round a U-shaped pocket (paper section 6)"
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
