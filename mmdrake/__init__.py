"""mmdrake: reactive control for mobile manipulation in Drake.

A reimplementation of Cameron, MacKenzie, Ward, Arkin and Book, "Reactive Control
for Mobile Manipulation" (Georgia Tech, 1993): motor schemas emit pseudo-wrenches,
MoveRobot maps them through Jacobians (eq. 3) and artificial damping (eq. 1) into
joint speeds for a synchro-drive base carrying a 5-DOF arm.
"""

__version__ = "0.2.0"
