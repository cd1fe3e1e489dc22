"""No module of quadtraj over 500 lines, no function over 60 lines of code.

The house keeps one concept per module and functions short enough to read at once. A
module is measured in physical lines (everything: docstrings, comments, blank lines). A
function is measured in *code lines*: the lines of its definition (decorators included)
that hold a token of code, so its docstring, its comments and its blank lines do not
count; a nested function counts toward the function that holds it, and is measured on
its own as well. Methods are named ``Class.method``.

Code that is still over lives in :data:`ALLOWED_MODULES` and :data:`ALLOWED_FUNCTIONS`,
each entry with its size when it was listed; the lists are meant only to shrink. An
entry that is no longer over its limit, or that grew, is reported as a warning by
``test_the_allow_lists_are_current`` (not a failure: the listed code is changed by
other work on its own schedule).
"""

from __future__ import annotations

import ast
import io
import tokenize
import warnings
from functools import cache
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "quadtraj"

MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 60

# Modules over the limit, by path below src/quadtraj, with their size when listed (still
# to be split).
ALLOWED_MODULES: dict[str, int] = {}

# Functions over the limit, as "path:qualname", with their code lines when listed (still
# to be split).
ALLOWED_FUNCTIONS: dict[str, int] = {}

_NOT_CODE = {
    tokenize.COMMENT,
    tokenize.NL,
    tokenize.NEWLINE,
    tokenize.INDENT,
    tokenize.DEDENT,
    tokenize.ENCODING,
    tokenize.ENDMARKER,
}


def _code_line_numbers(source: str) -> set[int]:
    """The line numbers that hold at least one token of code (strings included)."""
    lines: set[int] = set()
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type not in _NOT_CODE:
            lines.update(range(tok.start[0], tok.end[0] + 1))
    return lines


def _docstring_lines(node: ast.AST) -> set[int]:
    body = getattr(node, "body", [])
    first = body[0] if body else None
    if (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        return set(range(first.lineno, (first.end_lineno or first.lineno) + 1))
    return set()


def function_sizes(source: str) -> dict[str, int]:
    """Code lines of every function and method of ``source``, by qualified name."""
    code = _code_line_numbers(source)
    sizes: dict[str, int] = {}

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                name = f"{prefix}{child.name}"
                first = min([d.lineno for d in child.decorator_list] + [child.lineno])
                span = range(first, (child.end_lineno or child.lineno) + 1)
                skip = _docstring_lines(child)
                sizes[name] = sum(1 for line in span if line in code and line not in skip)
                visit(child, f"{name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(ast.parse(source), "")
    return sizes


def _modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def _key(path: Path) -> str:
    return path.relative_to(PACKAGE).as_posix()


@cache
def _module_sizes() -> dict[str, int]:
    return {_key(p): len(p.read_text(encoding="utf-8").splitlines()) for p in _modules()}


@cache
def _all_function_sizes() -> dict[str, int]:
    out = {}
    for path in _modules():
        for name, size in function_sizes(path.read_text(encoding="utf-8")).items():
            out[f"{_key(path)}:{name}"] = size
    return out


def test_no_module_is_over_the_limit():
    over = {k: n for k, n in _module_sizes().items() if n > MAX_MODULE_LINES}
    new = [f"{k} ({n} lines)" for k, n in sorted(over.items()) if k not in ALLOWED_MODULES]
    assert not new, f"modules over {MAX_MODULE_LINES} lines (split by concept): {new}"


def test_no_function_is_over_the_limit():
    over = {k: n for k, n in _all_function_sizes().items() if n > MAX_FUNCTION_LINES}
    new = [f"{k} ({n} lines)" for k, n in sorted(over.items()) if k not in ALLOWED_FUNCTIONS]
    assert not new, f"functions over {MAX_FUNCTION_LINES} code lines (split into steps): {new}"


def test_the_allow_lists_are_current():
    """Entries no longer over their limit (or gone), or grown, are reported as warnings.

    Advisory only: the listed code belongs to other parts of the house, which change on
    their own schedule; the warning names the entries to remove or to shrink.
    """
    modules, functions = _module_sizes(), _all_function_sizes()
    stale = [k for k in ALLOWED_MODULES if modules.get(k, 0) <= MAX_MODULE_LINES]
    stale += [k for k in ALLOWED_FUNCTIONS if functions.get(k, 0) <= MAX_FUNCTION_LINES]
    grown = [
        f"{k} ({modules[k]} > {n})" for k, n in ALLOWED_MODULES.items() if modules.get(k, 0) > n
    ]
    grown += [
        f"{k} ({functions[k]} > {n})"
        for k, n in ALLOWED_FUNCTIONS.items()
        if functions.get(k, 0) > n
    ]
    if stale:
        warnings.warn(
            f"tests/test_sizes.py: remove from the allow-lists (now within the limits): {stale}",
            UserWarning,
            stacklevel=1,
        )
    if grown:
        warnings.warn(
            f"tests/test_sizes.py: allow-listed code grew since it was listed: {grown}",
            UserWarning,
            stacklevel=1,
        )


def test_the_measure_skips_docstrings_comments_and_blank_lines():
    body = "\n".join(f"    x{i} = {i}" for i in range(61))
    source = (
        "class A:\n"
        "    @staticmethod\n"
        "    def f():\n"
        '        """A docstring\n\n        of four lines.\n        """\n'
        "        # a comment\n\n"
        + body.replace("    x", "        x")
        + "\n        return (\n            1,\n        )\n"
        "\n\ndef g():\n"
        "    def inner():\n"
        "        return 1\n\n"
        "    return inner\n"
    )
    sizes = function_sizes(source)
    # decorator, def, 61 assignments, a return over 3 lines
    assert sizes == {"A.f": 1 + 1 + 61 + 3, "g": 4, "g.inner": 2}


def test_a_function_one_line_over_is_found():
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    sizes = function_sizes(f"def long():\n{body}\n")
    assert sizes["long"] == MAX_FUNCTION_LINES + 1
