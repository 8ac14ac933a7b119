"""Self-avoidance (beyond the paper): the robot's own non-adjacent parts repel."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import LeafSystem

from mmdrake.core.avoid_static_obstacle import Proximity, RepulsionProfile, limb_wrench
from mmdrake.core.optional_input import OptionalInput
from mmdrake.core.pseudo_wrench import NO_WRENCHES, PseudoWrenches
from mmdrake.extensions.velocity_damper import SELF_MARGIN

INFLUENCE = 0.03  # m; self pairs closer than this repel


class AvoidSelf(LeafSystem):
    """Equal and opposite pseudo-forces at the closest points of the robot's own
    pairs in range (robot.SELF_PAIRS), a linear field from 0 at INFLUENCE to
    `gain` at the velocity damper's SELF_MARGIN. Internal forces: they cancel on
    the base joints, and only fold the arm away from the base.

    .. pydrake_system::

        name: AvoidSelf
        input_ports:
        - query
        - proximity
        - repulsion_scale (optional)
        output_ports:
        - wrenches

    `proximity` is the avoid-static-obstacle schema's (its self pairs);
    `repulsion_scale` (1), when connected, multiplies the field (the pilot).
    """

    def __init__(self, robot_geometries: dict, *, gain: float):
        super().__init__()
        self._profile = RepulsionProfile("linear", gain=gain, influence=INFLUENCE,
                                         margin=SELF_MARGIN)
        self._infos = {gid.get_value(): info for gid, info in robot_geometries.items()}
        self._query_port = self.DeclareAbstractInputPort(
            "query", AbstractValue.Make(QueryObject()))
        self._proximity_port = self.DeclareAbstractInputPort(
            "proximity", AbstractValue.Make(Proximity()))
        self._repulsion = OptionalInput(self.DeclareVectorInputPort("repulsion_scale", 1))
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc)

    def _calc(self, context, output):
        prox = self._proximity_port.EvalAbstract(context).get_value()
        if not prox.self_distance:
            output.set_value(NO_WRENCHES)
            return
        scale = self._repulsion.value(context)
        query = self._query_port.EvalAbstract(context).get_value()
        body, p_BP, force, torque, source = [], [], [], [], []
        rows = (body, p_BP, force, torque)
        keys = prox.self_keys()
        for k, distance in enumerate(prox.self_distance):
            magnitude = scale * self._profile(distance)
            if magnitude == 0.0:
                continue
            a, b = prox.self_ids[k]
            key_a, key_b = keys[k]
            f = magnitude * prox.self_normal[k]
            p_A, p_B = prox.self_points[k]
            limb_wrench(prox.rotation(query, a, key_a), self._infos[key_a], p_A, f, rows)
            limb_wrench(prox.rotation(query, b, key_b), self._infos[key_b], p_B, -f, rows)
            name = "self:{}-{}".format(*prox.self_parts[k])
            source += [name, name]
        if not body:
            output.set_value(NO_WRENCHES)
            return
        output.set_value(PseudoWrenches.of(
            np.array(body, dtype=np.int64), np.array(p_BP), np.array(force),
            np.array(torque), source))
