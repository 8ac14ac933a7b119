import math
import numpy as np

def step_scene(n: int, seed: int = 0) -> dict:
    """The step-cost layout: the robot in the middle of a 12 m room, one obstacle
    within the influence radius of its base (when n >= 1), the others scattered at
    least 1.5 m away (out of range, as most obstacles of a large scene are)."""
    rng = np.random.default_rng(seed)
    cx = cy = 6.0
    obstacles = []
    if n >= 1:
        obstacles.append({"name": "near", "shape": {"__tag__": "Cylinder", "radius": 0.15,
                                                    "length": 1.0},
                          "position": [cx + 0.343 + 0.15 + 0.12, cy + 0.1, 0.5]})
    kinds = ("Sphere", "Box", "Cylinder")
    while len(obstacles) < n:
        x, y = rng.uniform(0.5, 11.5, size=2)
        if math.hypot(x - cx, y - cy) < 1.5 or math.hypot(x - cx - 3, y - cy + 1) < 0.6:
            continue
        kind = kinds[len(obstacles) % 3]
        size = float(rng.uniform(0.1, 0.25))
        if kind == "Sphere":
            shape, z = {"__tag__": "Sphere", "radius": size}, float(rng.uniform(0.3, 1.3))
        elif kind == "Box":
            shape, z = {"__tag__": "Box", "size": [2 * size, 2 * size, 0.8]}, 0.4
        else:
            shape, z = {"__tag__": "Cylinder", "radius": size, "length": 0.8}, 0.4
        obstacles.append({"name": f"far_{len(obstacles)}", "shape": shape,
                          "position": [float(x), float(y), z]})
    return {"name": f"step_cost_{n}", "start": {"base_x": cx, "base_y": cy, "steer": 0.3,
                                                 "waist": -0.6, "shoulder": 0.15, "elbow": 0.3, "wrist_tilt": 0.3},
            "goal": [cx + 3.0, cy - 1.0, 0.6], "obstacles": obstacles,
            "room": {"size": [12.0, 12.0]}, "duration": 30.0, "control_period": 0.01}


