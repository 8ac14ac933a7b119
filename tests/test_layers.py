"""The package's layers: dependencies point one way, the paper's core alone.

    core <- extensions <- pilot <- perception <- sim <- outputs <- tools

A module may import from its own layer and the layers to its left only; nothing
under mmdrake/core imports from outside it. Modules stay short (about 400 lines
at most) and so do functions (80 lines at most).
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "mmdrake"
LAYERS = ("core", "extensions", "pilot", "perception", "sim", "outputs", "tools")
MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.name != "__main__.py")


def _layer(path: Path) -> str | None:
    parts = path.relative_to(PACKAGE).parts
    return parts[0] if len(parts) > 1 and parts[0] in LAYERS else None


def _imported(path: Path) -> set[str]:
    """The mmdrake modules a file imports (at any depth in the file)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("mmdrake")}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.startswith("mmdrake"):
                out.add(node.module)
                if node.module == "mmdrake":
                    out |= {f"mmdrake.{a.name}" for a in node.names}
    return out


def test_the_layers_exist_and_every_module_is_in_one():
    for layer in LAYERS:
        assert (PACKAGE / layer / "__init__.py").is_file(), layer
    loose = [p.name for p in MODULES if p.parent == PACKAGE]
    assert sorted(loose) == ["__init__.py", "resources.py"], loose


@pytest.mark.parametrize("path", [p for p in MODULES if _layer(p)],
                         ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_down_the_layers(path):
    mine = LAYERS.index(_layer(path))
    for module in _imported(path):
        parts = module.split(".")
        if len(parts) < 2 or parts[1] not in LAYERS:
            assert _layer(path) != "core", f"core imports {module}"
            continue
        assert LAYERS.index(parts[1]) <= mine, f"{path.name} imports {module}"


def test_nothing_in_core_imports_from_outside_core():
    """The paper readable in one folder (issue 17)."""
    for path in (PACKAGE / "core").glob("*.py"):
        outside = {m for m in _imported(path) if not m.startswith("mmdrake.core")}
        assert not outside, f"{path.name} imports {outside}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_modules_and_functions_stay_short(path):
    text = path.read_text()
    assert len(text.splitlines()) <= 420, f"{path.name}: {len(text.splitlines())} lines"
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            length = node.end_lineno - node.lineno + 1
            assert length <= 80, f"{path.name}:{node.lineno} {node.name}: {length} lines"
