"""The files shipped inside the package: the robot model and the scenarios.

They are found through importlib.resources, so a clone, an editable install and an
installed wheel all read the same files, and nothing is read from the repository's
root (whose `models` and `scenarios` are only links into the package).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import yaml

SCENARIO_SUFFIX = ".yaml"


def package_folder(name: str) -> Path:
    """A data folder of the package as a real path (Drake and the loaders need one)."""
    folder = resources.files("mmdrake") / name
    if not isinstance(folder, Path):
        raise RuntimeError(f"mmdrake/{name}: the package is not installed as files "
                           f"({folder}); install it unzipped")
    return folder


def shipped_scenarios() -> dict[str, Path]:
    """The scenarios shipped with mmdrake: {name: file}, sorted by name."""
    folder = package_folder("scenarios")
    return {p.stem: p for p in sorted(folder.iterdir())
            if p.suffix == SCENARIO_SUFFIX and p.is_file()}


def find_scenario(text: str) -> Path | None:
    """The file that a scenario argument names, or None when it names nothing.

    An existing path wins; otherwise `fig5_one_obstacle` or `fig5_one_obstacle.yaml`
    names a shipped scenario. Anything with a folder in it stays a path (None is
    only for a bare name that is neither), so its loader says what is wrong.
    """
    path = Path(text)
    if path.exists() or len(path.parts) != 1:
        return path
    name = text.removesuffix(SCENARIO_SUFFIX)
    return shipped_scenarios().get(name)


class _AnyTagLoader(yaml.SafeLoader):
    """Reads a scenario's plain fields, whatever the tags of its shapes."""


_AnyTagLoader.add_multi_constructor("!", lambda loader, suffix, node: None)


def description(path: Path) -> str:
    """The first line of a scenario file's `description` field ('' when it has none)."""
    try:
        data = yaml.load(path.read_text(), Loader=_AnyTagLoader)
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return ""
    text = data.get("description") if isinstance(data, dict) else None
    lines = str(text).strip().splitlines() if text else []
    return lines[0] if lines else ""
