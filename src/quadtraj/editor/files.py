"""The editor's writes: the mission file, and exports into its folder.

Every file is written atomically: into a temporary file in the same folder, then moved
over the target with :func:`os.replace`, so the target holds either the previous or the
new content, never a part; on any error the temporary file is removed and the previous
file is kept. Export names come from the page and are not trusted: only their last
path component is used, reduced to letters, digits, ``-``, ``_`` and ``.``, with the
format's suffix, and the result must lie in the mission's folder.
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path

from .._checks import describe
from ..errors import InvalidInputError
from ..io.formats import get_format
from ..io.mission_file import dump_mission
from ..io.mission_spec import Mission
from ..polynomial import PiecewisePolynomial

__all__: list[str] = []  # nothing here is user API (the names stay importable)

#: The export buttons: label -> (format name, writer options).
EXPORTS = {
    "Crazyflie CSV": ("crazyflie-csv", {"yaw_if_missing": 0.0}),
    "poly4d": ("poly4d", {"yaw_if_missing": 0.0}),
    "setpoints": ("setpoints-csv", {"rate_hz": 100.0}),
}

_MAX_NAME = 100


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """Call ``write(temporary_path)`` and move the result onto ``path`` atomically."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent
    )
    os.close(fd)
    try:
        write(Path(tmp))
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def save_mission(mission: Mission, path) -> Path:
    """Write ``mission`` (YAML, or JSON for a ``.json`` path) to ``path`` atomically."""
    path = Path(path)
    text = dump_mission(mission, format="json" if path.suffix.lower() == ".json" else "yaml")
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return path


def export_path(folder, name: str, suffix: str) -> Path:
    """Where an export called ``name`` (from the page) goes: always inside ``folder``.

    Raises
    ------
    InvalidInputError
        When nothing usable is left of ``name``.
    """
    folder = Path(folder).resolve()
    base = re.split(r"[\\/]", str(name))[-1]
    base = re.sub(r"[^A-Za-z0-9._-]", "_", base).lstrip(".")[:_MAX_NAME]
    if not base.strip("._-"):
        raise InvalidInputError(f"export name must contain a letter or digit; got {describe(name)}")
    if not base.lower().endswith(suffix):
        base += suffix
    target = (folder / base).resolve()
    if target.parent != folder:
        raise InvalidInputError(f"export name must stay in {folder}; got {describe(name)}")
    return target


def export(trajectory: PiecewisePolynomial, folder, name: str, label: str) -> Path:
    """Write ``trajectory`` as the export ``label`` (a key of :data:`EXPORTS`) in ``folder``."""
    if label not in EXPORTS:
        raise InvalidInputError(
            f"export must be one of {', '.join(EXPORTS)}; got {describe(label)}"
        )
    fmt_name, options = EXPORTS[label]
    fmt = get_format(fmt_name)
    target = export_path(folder, name, fmt.suffix)
    atomic_write(target, lambda tmp: fmt.write(trajectory, tmp, **options))
    return target
