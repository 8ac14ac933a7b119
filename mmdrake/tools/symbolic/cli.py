"""`mmdrake symbolic`: the command line of the symbolic derivation."""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from pathlib import Path

from mmdrake.core.robot import TIP_FRAME
from mmdrake.tools import signals
from mmdrake.tools.symbolic.common import LANGS, WHATS, UnknownNameError
from mmdrake.tools.symbolic.model import SymbolicRobot
from mmdrake.tools.symbolic.printing import default_function_name, render


def register_cli(sub) -> None:
    """Adds `mmdrake symbolic` to the command line's subparsers."""
    p = sub.add_parser(
        "symbolic", help="derive kinematics/dynamics symbolically, print text, LaTeX, C",
        description="Derive, from models/mrv2_a251.urdf with Drake's symbolic plant, a "
        "frame's position or pose, a point's Jacobian, the mass matrix or the gravity "
        "terms, with the link lengths (L4, L5, L6, d2, d3) as symbols, simplified with "
        "sympy (paper section 3, motion.m). Positions are named as in the paper: x, y, "
        "q1 (steer), q3..q7 (waist, shoulder, elbow, wrist tilt, wrist twist).",
        epilog="examples:\n"
        "  mmdrake symbolic                      # gripper tip x, y, z as text\n"
        "  mmdrake symbolic --lang c-paper       # ee_world->x = ...; as in the paper\n"
        "  mmdrake symbolic --what jacobian --frame elbow --lang c --out J_elbow.c\n"
        "  mmdrake symbolic --what mass-matrix --inertia symbolic --lang latex\n"
        "  mmdrake symbolic --list               # frames, joints and symbols",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--what", default="position", choices=WHATS,
                   help="what to derive (default position; jacobian is 6 x nv, angular "
                        "rows first; mass-matrix and gravity ignore --frame)")
    p.add_argument("--frame", default=TIP_FRAME,
                   help=f"a frame or joint name (a joint means its child frame, on its "
                        f"axis); default {TIP_FRAME}. --list shows them")
    p.add_argument("--offset", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="the point, in the frame (m); default its origin")
    p.add_argument("--lang", default="text", choices=LANGS,
                   help="output: text, latex, c (a function), c-paper (the paper's "
                        "`ee_world->x = ...;` lines), python (a function); default text")
    p.add_argument("--inertia", default="numeric", choices=("numeric", "symbolic"),
                   help="masses and inertias as the model's numbers (default) or as "
                        "symbols m_<body>, c<axis>_<body>, I<ab>_<body>")
    p.add_argument("--name", help="function name for --lang c / python "
                                  "(default mmdrake_<what>_<frame>)")
    p.add_argument("--out", help="write to this file (atomically) instead of stdout")
    p.add_argument("--list", action="store_true",
                   help="list the frames, joints and symbols, then exit")
    p.set_defaults(func=_cli)


def _check_out(path: Path) -> None:
    """Fails before the derivation when `path` could not be written."""
    from mmdrake.sim.config import ScenarioError

    if path.is_dir():
        raise ScenarioError("mmdrake symbolic", "--out", f"{path} is a folder; "
                            "name a file")
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise ScenarioError("mmdrake symbolic", "--out", f"cannot write {path}: "
                            f"{folder} is not a folder")


def _cli(args) -> int:
    from mmdrake.outputs.files import write_text
    from mmdrake.sim.config import ScenarioError

    t0 = time.perf_counter()
    robot = SymbolicRobot(inertia=args.inertia)
    if args.list:
        print("frames: " + ", ".join(robot.frame_names()))
        print("joints: " + ", ".join(robot.joint_names()))
        print("positions: " + ", ".join(f"{s} = {j}" for s, j in
                                        zip(robot.q, robot.joints, strict=True)))
        print("parameters: " + ", ".join(f"{s} = {float(v):g} ({robot.param_docs[s]})"
                                         for s, v in robot.params.items()))
        return 0
    if args.name is not None and not re.fullmatch(r"[A-Za-z_]\w*", args.name):
        raise ScenarioError("mmdrake symbolic", "--name",
                            f"{args.name!r} is not a C/Python identifier")
    if not all(math.isfinite(v) for v in args.offset or ()):
        raise ScenarioError("mmdrake symbolic", "--offset", "must be finite numbers")
    if args.out:
        _check_out(Path(args.out))
    try:
        d = robot.derive(args.what, args.frame, args.offset)
    except UnknownNameError as e:
        raise ScenarioError("mmdrake symbolic", e.option, str(e)) from None
    frame = None if args.what in ("mass-matrix", "gravity") else args.frame
    text = render(d, args.lang, args.name or default_function_name(d, frame))
    if args.out:
        try:
            write_text(args.out, text)
        except OSError as e:
            if signals.received() is not None:  # what an interrupt became
                raise
            raise ScenarioError("mmdrake symbolic", "--out", f"cannot write {args.out}: "
                                f"{e.strerror or e}") from None
        print(f"wrote {args.out}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    print(f"mmdrake symbolic: {d.what} derived in {d.seconds:.2f} s "
          f"({time.perf_counter() - t0:.2f} s in all)", file=sys.stderr)
    return 0
