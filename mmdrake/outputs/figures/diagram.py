"""The built system diagram as Graphviz source and SVG, in figure 1's order."""

from __future__ import annotations

import html
import shutil
import subprocess
from pathlib import Path

from mmdrake.outputs.files import write_text

_ORDER = ("integrator", "position_to_pose", "scene_graph", "move_to_goal",
          "avoid_static_obstacle", "artificial_damping", "move_robot", "sliding",
          "force_steering", "commanded_base", "speed_limits", "velocity_damper",
          "run_monitor")
# The layers the systems come from, drawn as clusters: the paper's motor schemas,
# the extensions beyond it, the pilot (paper 6).
_CLUSTERS = (("mmdrake.core.", "motor schemas (the paper)", "#4a8a3f"),
             ("mmdrake.extensions.", "extensions (beyond the paper)", "#8a5a3f"),
             ("mmdrake.pilot.", "pilot (paper 6)", "#5a3f8a"))
_FILL = {"integrator": "#fde7c8", "position_to_pose": "#e4e4e4", "scene_graph": "#e4e4e4",
         "move_to_goal": "#d6ecd2", "avoid_static_obstacle": "#d6ecd2",
         "artificial_damping": "#dde6f6", "move_robot": "#f9d7d7", "run_monitor": "#efefef"}


def _node_label(system) -> str:
    """An HTML-like Graphviz label: name, class, inputs on the left, outputs right."""
    name = html.escape(system.get_name())
    cls = html.escape(type(system).__name__)
    ins = [system.get_input_port(i).get_name() for i in range(system.num_input_ports())]
    outs = [system.get_output_port(i).get_name()
            for i in range(system.num_output_ports())]
    rows = max(len(ins), len(outs), 1)
    cells = []
    for r in range(rows):
        left = (f'<td port="i{r}" align="left">{html.escape(ins[r])}</td>'
                if r < len(ins) else '<td border="0"></td>')
        right = (f'<td port="o{r}" align="right">{html.escape(outs[r])}</td>'
                 if r < len(outs) else '<td border="0"></td>')
        cells.append(f"<tr>{left}{right}</tr>")
    return (f'<<table border="0" cellborder="1" cellspacing="0" cellpadding="3">'
            f'<tr><td colspan="2" border="0"><b>{name}</b><br/>'
            f'<font point-size="9">{cls}</font></td></tr>{"".join(cells)}</table>>')


def diagram_dot(built) -> str:
    """Graphviz source of the built diagram: every system, every port connection.

    Read from the Diagram itself (`GetSystems`, `connection_map`), so it shows the
    wiring as built; the layout follows figure 1 (state -> schemas -> MoveRobot ->
    integrator), with the feedback edge drawn back.
    """
    diagram = built.diagram
    systems = list(diagram.GetSystems())
    ids = {id(s): f"s{k}" for k, s in enumerate(systems)}
    rank = {n: k for k, n in enumerate(_ORDER)}
    lines = [f'digraph "{diagram.get_name()}" {{',
             '  rankdir=LR; nodesep=0.25; ranksep=0.6; newrank=true;',
             '  node [shape=plaintext, fontname="Helvetica", fontsize=11];',
             '  edge [fontname="Helvetica", fontsize=8, color="#555555", arrowsize=0.7];',
             f'  label=<<b>{html.escape(diagram.get_name())}</b>: the diagram as wired by '
             f'mmdrake.sim.builder.build_diagram<br/><font point-size="10">red: the '
             f'feedback edge (rates into the integrator); the MultibodyPlant is the '
             f'kinematic model inside position_to_pose</font>>; labelloc=t; '
             f'fontname="Helvetica"; fontsize=13;']
    lines += _clusters(built, systems, ids)
    lines += _edges(diagram, ids, rank)
    lines.append("}")
    return "\n".join(lines) + "\n"


def _clusters(built, systems, ids) -> list[str]:
    """The schemas and extensions in clusters by layer; the rest filled by role."""
    schema_ids = {id(s) for s in built.schemas}
    lines, placed = [], set()
    for prefix, label, color in _CLUSTERS:
        members = [s for s in systems if type(s).__module__.startswith(prefix)
                   and (id(s) in schema_ids or prefix != "mmdrake.core.")]
        if not members:
            continue
        lines.append(f'  subgraph cluster_{prefix.split(".")[1]} {{ label="{label}"; '
                     f'style="rounded,dashed"; color="{color}"; fontsize=10;')
        lines += [f'    {ids[id(s)]} [label={_node_label(s)}];' for s in members]
        lines.append("  }")
        placed |= {id(s) for s in members}
    for s in systems:
        if id(s) in placed or id(s) in schema_ids:
            continue
        fill = _FILL.get(s.get_name(), "#f4f0ff")
        lines.append(f'  {ids[id(s)]} [label={_node_label(s)}, style=filled, '
                     f'fillcolor="{fill}"];')
    user = [s for s in systems if id(s) in schema_ids and id(s) not in placed]
    lines += [f'  {ids[id(s)]} [label={_node_label(s)}];' for s in user]
    return lines


def _edges(diagram, ids, rank) -> list[str]:
    """Every port connection, in a fixed order (the SVG is the same every run)."""
    order = {key: k for k, key in enumerate(ids)}
    edges = sorted(diagram.connection_map().items(),
                   key=lambda e: (order[id(e[1][0])], int(e[1][1]), order[id(e[0][0])],
                                  int(e[0][1])))
    lines = []
    for (dst, in_index), (src, out_index) in edges:
        back = rank.get(src.get_name(), 0) > rank.get(dst.get_name(), 99)
        attrs = ' [constraint=false, color="#b03030", penwidth=1.4]' if back else ""
        lines.append(f'  {ids[id(src)]}:o{int(out_index)}:e -> '
                     f'{ids[id(dst)]}:i{int(in_index)}:w{attrs};')
    return lines


def dot_available() -> bool:
    """Whether Graphviz's `dot` is on PATH (diagram_svg needs it)."""
    return shutil.which("dot") is not None


def diagram_svg(built) -> str:
    """The diagram as SVG text (needs Graphviz's `dot`: Debian package graphviz)."""
    if not dot_available():
        raise RuntimeError("Graphviz 'dot' is not installed (Debian package graphviz; "
                           "scripts/setup-system.sh run installs it)")
    proc = subprocess.run(["dot", "-Tsvg"], input=diagram_dot(built), text=True,
                          capture_output=True, check=False, timeout=60)
    if proc.returncode != 0:
        raise RuntimeError(f"dot failed: {proc.stderr.strip().splitlines()[:1]}")
    return proc.stdout


def save_diagram_svg(built, path: str | Path) -> Path:
    """Writes the diagram SVG atomically."""
    return write_text(path, diagram_svg(built))
