"""One word per concept: the glossary's words (docs/glossary.rst) everywhere users meet them.

The glossary names a deprecated synonym for some concepts: "piece" for a segment,
``after_end`` / ``before_start`` for the outside policy, ``integrator_step`` for the
integration step, ``fmt`` for the format, ``start_derivatives`` / ``goal_derivatives``
for the end conditions. These tests look for them in the public API (parameters and
docstrings of every name in ``quadtraj.__all__`` and the subpackages' ``__all__``), in
every string of the library's source (messages, command-line help), in the command-line
flags, in the mission keys a file is written with, and in the README and the docs.
A deprecated synonym may remain only as a documented alias (a keyword whose default is
``None`` and whose entry says it is deprecated), in a name taken from the Crazyflie
firmware (``MAX_PIECES``, ``CompressedPiece``, ``max_pieces``), or in the two
machine-read output keys the glossary lists.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import inspect
import re
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "quadtraj"

#: Prose: "piece" or "pieces" as a word ("piecewise" and ``max_pieces`` are other words).
PROSE = re.compile(r"\b[Pp]ieces?\b")
#: Parameter names built on a deprecated synonym.
DEPRECATED_KEYWORD = re.compile(
    r"piece|^after_end$|^before_start$|^integrator_step$|^fmt$|^start_derivatives$|"
    r"^goal_derivatives$"
)
#: Names from the Crazyflie firmware, which keep its word.
FIRMWARE_NAMES = {"max_pieces"}
#: Machine-read output keys kept for the scripts that read them (the glossary says so).
OUTPUT_KEYS = {"pieces", "overshoot_per_piece"}
#: Paragraphs about the Crazyflie firmware use its word.
FIRMWARE_CONTEXT = re.compile(r"firmware|cflib|Crazyflie|crazyflie|poly4d")

# Other rooms' names and files that still use a deprecated synonym, with the glossary's
# word they should take; an entry that is no longer needed warns.
PENDING_KEYWORDS: dict[str, set[str]] = {}  # public name -> deprecated keywords still used
PENDING_DOCSTRINGS: set[str] = set()  # names whose docstrings still use a deprecated word
PENDING_FILES: set[str] = set()  # src/ files (relative) whose strings still say "piece"


def _public_objects():
    """(qualified name, object) of every public name and of its classes' public methods."""
    import quadtraj

    modules = ["quadtraj"] + [
        f"quadtraj.{p.name}" for p in sorted(SRC.iterdir()) if (p / "__init__.py").exists()
    ]
    seen, out = set(), []
    for module in modules:
        if module.split(".")[-1].startswith("_"):
            continue
        mod = importlib.import_module(module)
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name)
            if not callable(obj) or id(obj) in seen:
                continue
            seen.add(id(obj))
            out.append((f"{module}.{name}", obj))
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():  # the class itself holds __init__'s
                    if not attr.startswith("_"):
                        func = getattr(member, "__func__", member)
                        if inspect.isfunction(func):
                            out.append((f"{module}.{name}.{attr}", func))
    assert quadtraj.plan in [o for _, o in out]
    return out


PUBLIC = _public_objects()


def _parameter_entries(doc: str) -> dict[str, str]:
    """Each numpydoc parameter entry's text, keyed by every name its line lists."""
    entries: dict[str, str] = {}
    current: list[str] = []
    for line in doc.splitlines():
        head = re.match(r"^\s{0,8}([A-Za-z_][\w, ]*?)\s*(?::.*)?$", line)
        if head and line.strip() and not line.startswith(" " * 9) and ":" in line:
            current = [n.strip() for n in head.group(1).split(",")]
            for n in current:
                entries[n] = line
        elif current and line.strip():
            for n in current:
                entries[n] += "\n" + line
    return entries


def deprecated_words(obj) -> list[str]:
    """What in ``obj``'s signature and docstring uses a deprecated synonym."""
    doc = inspect.getdoc(obj) or ""
    entries = _parameter_entries(doc)
    found = []
    try:
        params = inspect.signature(obj).parameters.values()
    except (TypeError, ValueError):
        params = []
    aliases = set()
    for p in params:
        if not DEPRECATED_KEYWORD.search(p.name) or p.name in FIRMWARE_NAMES:
            continue
        entry = entries.get(p.name, "")
        if p.default is None and "deprecated" in entry.lower():
            aliases.add(p.name)
        else:
            found.append(f"parameter `{p.name}`")
    kept = [line for line in doc.splitlines() if not any(a in line for a in aliases)]
    for alias in aliases:  # the alias's own entry may say "piece"
        kept = [line for line in kept if line not in entries[alias].splitlines()]
    found += [f"docstring: {line.strip()!r}" for line in kept if PROSE.search(line)]
    return [f for f in found if not FIRMWARE_CONTEXT.search(f)]


@pytest.mark.parametrize(("name", "obj"), PUBLIC, ids=[n for n, _ in PUBLIC])
def test_public_parameters_and_docstrings_use_the_glossarys_words(name, obj):
    found = deprecated_words(obj)
    pending = {f"parameter `{k}`" for k in PENDING_KEYWORDS.get(name, ())}
    if name in PENDING_DOCSTRINGS:
        pending |= {f for f in found if f.startswith("docstring:")} or {"(none)"}
    if pending - set(found):
        warnings.warn(f"{name}: PENDING_KEYWORDS no longer needed", stacklevel=2)
    assert not set(found) - pending, f"{name}: {sorted(set(found) - pending)}"


def test_the_check_finds_a_deprecated_word_and_accepts_a_documented_alias():
    def old(traj, *, samples_per_piece=64):
        """Sample every piece."""

    def aliased(traj, *, samples_per_segment=64, samples_per_piece=None):
        """Sample every segment.

        Parameters
        ----------
        traj : PiecewisePolynomial
            The trajectory.
        samples_per_segment : int
            Points per segment.
        samples_per_piece : int, optional
            The deprecated name of ``samples_per_segment``: points per piece.
        """

    def undocumented(traj, *, fmt=None):
        """Write in a format."""

    assert deprecated_words(old) == [
        "parameter `samples_per_piece`",
        "docstring: 'Sample every piece.'",
    ]
    assert deprecated_words(aliased) == []
    assert deprecated_words(undocumented) == ["parameter `fmt`"]


def _strings(path: Path):
    """(line, text) of every string constant in a module, docstrings included."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            yield node.lineno, node.value


def _prose_in_strings(path: Path) -> list[str]:
    """Strings using "piece" outside the firmware's context and a deprecated alias's entry
    (a line that says "deprecated", or whose next line does)."""
    out = []
    for line, text in _strings(path):
        if text in OUTPUT_KEYS:
            continue
        for paragraph in text.split("\n\n"):
            if FIRMWARE_CONTEXT.search(paragraph):
                continue
            rows = [*paragraph.splitlines(), ""]
            for i, row in enumerate(rows[:-1]):
                if PROSE.search(row) and "deprecated" not in (row + rows[i + 1]).lower():
                    out.append(f"{path.relative_to(SRC)}:{line}: {row.strip()[:80]!r}")
    return out


def test_messages_help_and_docstrings_in_the_source_say_segment():
    found, pending_seen = [], set()
    for path in sorted(SRC.rglob("*.py")):
        rel = str(path.relative_to(SRC))
        hits = _prose_in_strings(path)
        if rel not in PENDING_FILES:
            found += hits
        elif hits:
            pending_seen.add(rel)
    if PENDING_FILES - pending_seen:
        warnings.warn(
            f"PENDING_FILES no longer needed: {PENDING_FILES - pending_seen}", stacklevel=2
        )
    assert not found, "\n".join(found)


def test_the_source_scan_finds_a_message(tmp_path, monkeypatch):
    module = tmp_path / "fake.py"
    module.write_text(
        'raise ValueError(f"`times`: piece {i} lasts {d} s")\n'
        'KEY = "pieces"\n'
        '"""The firmware calls a segment a piece."""\n'
    )
    monkeypatch.setattr(f"{__name__}.SRC", tmp_path)
    found = _prose_in_strings(module)
    assert len(found) == 1 and "piece" in found[0] and found[0].startswith("fake.py:1:")


def _cli_actions():
    from quadtraj.cli.app import build_parser

    parsers = [("quadtraj", build_parser())]
    out = []
    while parsers:
        name, parser = parsers.pop()
        for action in parser._actions:
            out.append((name, action))
            if isinstance(action, argparse._SubParsersAction):
                parsers += [(f"{name} {sub}", p) for sub, p in action.choices.items()]
    return out


def test_command_line_flags_and_help_use_the_glossarys_words():
    actions = _cli_actions()
    assert any("--format" in a.option_strings for _, a in actions)  # the walk reaches export
    bad = []
    for command, action in actions:
        for flag in action.option_strings:
            if DEPRECATED_KEYWORD.search(flag.lstrip("-").replace("-", "_")):
                bad.append(f"{command} {flag}")
        if action.help and PROSE.search(action.help) and not FIRMWARE_CONTEXT.search(action.help):
            bad.append(f"{command} {action.option_strings}: {action.help!r}")
    assert not bad, bad


@pytest.mark.parametrize("mission", sorted((ROOT / "examples" / "missions").glob("*.yaml")))
def test_missions_are_written_with_the_glossarys_keys(mission):
    from quadtraj import load_mission
    from quadtraj.io.mission_file import mission_to_dict

    def keys(value, path=""):
        if isinstance(value, dict):
            for k, v in value.items():
                yield f"{path}{k}"
                yield from keys(v, f"{path}{k}.")
        elif isinstance(value, list):
            for v in value:
                yield from keys(v, path)

    written = list(keys(mission_to_dict(load_mission(mission))))
    assert "waypoints" in written
    bad = [k for k in written if DEPRECATED_KEYWORD.search(k.rpartition(".")[2])]
    assert not bad, bad


@pytest.mark.parametrize(
    "page",
    [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.rst"))],
    ids=lambda p: p.name,
)
def test_the_readme_and_the_docs_say_segment(page):
    if page.name in ("glossary.rst", "api.rst"):
        pytest.skip("the glossary defines the deprecated synonyms; api.rst is generated")
    bad = [
        paragraph.strip()[:100]
        for paragraph in page.read_text(encoding="utf-8").split("\n\n")
        if PROSE.search(paragraph) and not FIRMWARE_CONTEXT.search(paragraph)
    ]
    assert not bad, bad
