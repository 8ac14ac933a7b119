"""What the robot senses (issue 21): the sonar ring, the wrist camera and the
obstacle map fed by them, which the schemas read in place of ground truth."""
