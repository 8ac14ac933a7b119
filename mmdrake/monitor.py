"""The run monitor: logs every control step and decides when a run ends.

Status (paper 4, step 1, plus the failure modes a reactive controller has):
`reached` when the end effector is within the goal tolerance; `stuck` when the
end effector's best distance to the goal has not improved by `stuck_progress` in
the last `stuck_time` seconds; otherwise the run goes on until its duration
(`timeout`, decided by the runner).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import LeafSystem

from mmdrake.robot import RATES, RobotModel

REPORT_RADIUS = 2.0  # m: clearances beyond this are logged as this bound


class RunMonitor(LeafSystem):
    """Logs time, positions, commanded rates, tip, distance to goal and clearance.

    Inputs: `position` (nq), `rates` (7), `tip_position` (3), `goal_distance` (1),
    `query` (QueryObject). It publishes every control period, at the same instants
    as the integrator's update, so row k holds q_k and the rates commanded from it.
    Clearance is the smallest signed distance between any robot geometry and any
    obstacle (from SceneGraph, up to REPORT_RADIUS).
    """

    def __init__(self, robot: RobotModel, robot_geometries: dict,
                 obstacle_names: dict, period: float, stop):
        super().__init__()
        self._robot_ids = set(robot_geometries)
        self._geometry_names = {g: i.name for g, i in robot_geometries.items()}
        self._obstacles = dict(obstacle_names)
        self._tolerance = stop.goal_tolerance
        self._stuck_time = stop.stuck_time
        self._stuck_progress = stop.stuck_progress
        self._ports = {
            "position": self.DeclareVectorInputPort("position", robot.nq),
            "rates": self.DeclareVectorInputPort("rates", len(RATES)),
            "tip_position": self.DeclareVectorInputPort("tip_position", 3),
            "goal_distance": self.DeclareVectorInputPort("goal_distance", 1),
            "query": self.DeclareAbstractInputPort("query",
                                                   AbstractValue.Make(QueryObject())),
        }
        self.DeclarePeriodicPublishEvent(period, 0.0, self._log)
        self.reset()

    def reset(self):
        """Forgets the log (call before simulating the diagram again)."""
        self.rows: dict[str, list] = {k: [] for k in (
            "t", "q", "rates", "tip", "goal_distance", "clearance")}
        self.closest: tuple[float, str, str] = (np.inf, "", "")
        self.part_clearance: dict[str, float] = {}
        self.status: str | None = None
        self.status_time: float | None = None
        self._best = np.inf
        self._best_time = 0.0

    def _clearance(self, context, t: float) -> float:
        if not self._obstacles:
            return np.inf
        query = self._ports["query"].Eval(context)
        best = REPORT_RADIUS
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(REPORT_RADIUS):
            a, b = pair.id_A, pair.id_B
            if a in self._obstacles and b in self._robot_ids:
                robot_id, obstacle_id = b, a
            elif b in self._obstacles and a in self._robot_ids:
                robot_id, obstacle_id = a, b
            else:
                continue
            if pair.distance < best:
                best = pair.distance
            part = self._geometry_names[robot_id]
            if pair.distance < self.part_clearance.get(part, np.inf):
                self.part_clearance[part] = pair.distance
            if pair.distance < self.closest[0]:
                self.closest = (pair.distance, self._geometry_names[robot_id],
                                self._obstacles[obstacle_id])
        return best

    def _log(self, context):
        t = context.get_time()
        p = self._ports
        distance = float(p["goal_distance"].Eval(context)[0])
        self.rows["t"].append(t)
        self.rows["q"].append(p["position"].Eval(context).copy())
        self.rows["rates"].append(p["rates"].Eval(context).copy())
        self.rows["tip"].append(p["tip_position"].Eval(context).copy())
        self.rows["goal_distance"].append(distance)
        self.rows["clearance"].append(self._clearance(context, t))
        if self.status is not None:
            return
        if distance <= self._tolerance:
            self.status, self.status_time = "reached", t
        elif distance < self._best - self._stuck_progress:
            self._best, self._best_time = distance, t
        elif t - self._best_time >= self._stuck_time:
            self.status, self.status_time = "stuck", t

    def trajectory(self) -> dict[str, np.ndarray]:
        """The log as arrays: t (n), q (n x nq), rates (n x 7), tip (n x 3), ..."""
        return {k: np.array(v) for k, v in self.rows.items()}
