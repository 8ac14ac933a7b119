"""Every mmdrake LeafSystem documents its ports as Drake does (`.. pydrake_system::`),
and the block names exactly the ports the system declares, in order."""

import re

import pytest

from mmdrake.resources import shipped_scenarios
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.loading import load_scenario


def _block(doc: str) -> dict[str, list[str]]:
    """The port lists of a docstring's `.. pydrake_system::` block."""
    assert doc and ".. pydrake_system::" in doc, "no pydrake_system block"
    text = doc.split(".. pydrake_system::", 1)[1]
    out, current = {"input_ports": [], "output_ports": []}, None
    for line in text.splitlines()[1:]:
        stripped = line.strip()
        if not stripped:
            if current is not None and out[current]:
                break
            continue
        if stripped.rstrip(":") in out:
            current = stripped.rstrip(":")
        elif stripped.startswith("- ") and current:
            out[current].append(re.sub(r"\s*\(optional\)$", "", stripped[2:]))
        elif not stripped.startswith("name:"):
            break
    return out


def _systems():
    """One of each mmdrake system: the default diagram holds every extension and
    the pilot; a user schema is not the package's."""
    built = build_diagram(load_scenario(shipped_scenarios()["pilot_timed"]))
    seen = {}
    for system in built.diagram.GetSystems():
        if type(system).__module__.startswith("mmdrake."):
            seen.setdefault(type(system).__name__, system)
    return sorted(seen.items())


SYSTEMS = _systems()


def test_the_default_diagram_holds_every_layer():
    modules = {type(s).__module__.split(".")[1] for _, s in SYSTEMS}
    assert modules == {"core", "extensions", "pilot", "sim"}


@pytest.mark.parametrize("name,system", SYSTEMS, ids=[n for n, _ in SYSTEMS])
def test_port_block_names_the_declared_ports(name, system):
    block = _block(type(system).__doc__)
    inputs = [system.get_input_port(i).get_name() for i in range(system.num_input_ports())]
    outputs = [system.get_output_port(i).get_name()
               for i in range(system.num_output_ports())]
    if block["input_ports"][-2:] == ["...", "wrenches_{n-1}"]:  # MoveRobot's n schemas
        head = block["input_ports"][:-2]
        assert inputs[:len(head)] == head
        assert all(p.startswith("wrenches_") for p in inputs[len(head) - 1:])
    else:
        assert inputs == block["input_ports"]
    assert outputs == block["output_ports"]
