"""Reading and writing files safely: bounded, strict and atomic.

Reading: only regular files are opened (a FIFO or a device such as ``/dev/zero`` is
refused before it can block or flood), at most :data:`MAX_FILE_BYTES` are read, and
parsed JSON/YAML documents are limited to :data:`MAX_DEPTH` levels and
:data:`MAX_NODES` values (counted before anything walks them, so a YAML alias bomb
is refused in microseconds). Duplicate keys are errors in both. Every error is one line.

Writing: :func:`atomic_write` writes a temporary file in the target's folder and
renames it over the target (``os.replace``), so a write that fails midway (full disk,
file-size limit, kill) leaves the old file as it was. :func:`check_output_path`
refuses, before any work, an output that would overwrite an input or cannot be written.

Every file format of :mod:`quadtraj.io` and the command line read and write through
these; they are public for that reason but not part of the package's top-level API.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import stat
import tempfile
from pathlib import Path

import yaml

from .._checks import describe
from ..errors import InvalidInputError

__all__: list[str] = []

#: Largest file the readers accept, bytes.
MAX_FILE_BYTES = 64 * 1024 * 1024
#: Deepest nesting of lists and mappings in a JSON or YAML document.
MAX_DEPTH = 64
#: Most values (scalars, lists and mappings, aliases counted each time they are used)
#: in a JSON or YAML document.
MAX_NODES = 1_000_000


def _as_path(path, what: str) -> Path:
    if isinstance(path, bytes) or not isinstance(path, str | os.PathLike):
        raise InvalidInputError(
            f"the {what} path must be a str or os.PathLike; got {type(path).__name__}"
        )
    return Path(path)


def read_bytes(path, what: str, limit: int = MAX_FILE_BYTES) -> bytes:
    """A regular file's bytes, at most ``limit`` of them, or InvalidInputError.

    The file is opened without blocking and checked with ``fstat`` before reading, so a
    FIFO or a device is refused instead of blocking or flooding memory.
    """
    p = _as_path(path, what)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise InvalidInputError(f"{what} file not found: {str(p)!r}") from None
    except IsADirectoryError:
        raise InvalidInputError(f"{what} path {str(p)!r} is a directory, not a file") from None
    except OSError as exc:
        raise InvalidInputError(
            f"{what} file {str(p)!r} cannot be opened: {exc.strerror}"
        ) from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        kind = "a directory" if stat.S_ISDIR(info.st_mode) else "not a regular file"
        raise InvalidInputError(
            f"{what} path {str(p)!r} is {kind} (a FIFO, device or socket is refused)"
        )
    with os.fdopen(fd, "rb") as f:
        if info.st_size > limit:
            raise InvalidInputError(
                f"{what} file {str(p)!r} has {info.st_size} bytes; at most {limit} are read"
            )
        data = f.read(limit + 1)
    if len(data) > limit:
        raise InvalidInputError(f"{what} file {str(p)!r} has more than {limit} bytes")
    return data


def read_text(path, what: str, limit: int = MAX_FILE_BYTES) -> str:
    """A regular UTF-8 text file's content (see :func:`read_bytes`), or InvalidInputError."""
    data = read_bytes(path, what, limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidInputError(
            f"{what} file {str(path)!r} is not UTF-8 text (byte {exc.start})"
        ) from None


# ---------------------------------------------------------------------- writing
def check_output_path(path, what: str = "output", inputs=()) -> Path:
    """The output path, refused when it names a folder or one of the ``inputs``."""
    p = _as_path(path, what)
    text = os.fspath(path)
    if not text or text.endswith(("/", os.sep)) or p.is_dir():
        raise InvalidInputError(f"the {what} path {describe(text)} names a folder, not a file")
    if not p.parent.is_dir():
        raise InvalidInputError(
            f"the {what} path {describe(text)}: No such file or directory: {describe(str(p.parent))}"
        )
    for source in inputs:
        s = Path(source)
        same = p.resolve() == s.resolve()
        with contextlib.suppress(OSError):
            same = same or (p.exists() and os.path.samefile(p, s))
        if same:
            raise InvalidInputError(
                f"the {what} path {describe(text)} is the input file; write to another file"
            )
    return p


@contextlib.contextmanager
def atomic_path(path, what: str = "output"):
    """Yield a temporary path beside ``path`` (same suffix), renamed onto it on success.

    On any error the temporary file is removed and the old ``path`` is untouched.
    """
    p = check_output_path(path, what)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=f".tmp{p.suffix}", dir=p.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        with contextlib.suppress(FileNotFoundError):
            os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path, data: str | bytes, what: str = "output") -> None:
    """Write ``data`` (text as UTF-8) to ``path`` atomically; see :func:`atomic_path`."""
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    with atomic_path(path, what) as tmp, open(tmp, "wb") as f:
        f.write(raw)
        f.flush()
        os.fsync(f.fileno())


# ---------------------------------------------------------------------- documents
def check_structure(data, source: str, error: type[Exception] = InvalidInputError):
    """Return ``data`` if it nests at most MAX_DEPTH deep and holds at most MAX_NODES values.

    Iterative, and stops counting at the limit, so shared (aliased) subtrees that would
    expand to billions of values cost no more than the limit.
    """
    stack = [(data, 1)]
    count = 0
    while stack:
        value, depth = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise error(
                f"{source}: the document holds more than {MAX_NODES} values (aliases "
                "counted each time they are used)"
            )
        if isinstance(value, dict | list):
            if depth > MAX_DEPTH:
                raise error(f"{source}: the document nests deeper than {MAX_DEPTH} levels")
            items = value.values() if isinstance(value, dict) else value
            stack.extend((v, depth + 1) for v in items)
    return data


def _unique_keys(pairs):
    out = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key)
        out[key] = value
    return out


class _DuplicateKey(Exception):
    pass


def load_json(text: str, source: str = "<text>", error: type[Exception] = InvalidInputError):
    """Parse JSON text: duplicate keys, NaN/Infinity, deep nesting and size are errors."""

    def constant(name):
        raise error(f"{source}: not valid JSON: {name} is not a JSON number")

    try:
        data = json.loads(text, object_pairs_hook=_unique_keys, parse_constant=constant)
    except _DuplicateKey as exc:
        raise error(f"{source}: duplicate key {describe_key(exc.args[0])}") from None
    except json.JSONDecodeError as exc:
        raise error(
            f"{source}: not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}"
        ) from None
    except RecursionError:
        raise error(f"{source}: the document nests deeper than {MAX_DEPTH} levels") from None
    return check_structure(data, source, error)


def describe_key(key) -> str:
    """A mapping key as short text for an error message (its repr, cut at 60 characters)."""
    text = repr(key)
    return text if len(text) <= 60 else text[:57] + "..."


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader that also reads ``1e-5`` as a float, as YAML 1.2 does,
    refuses duplicate keys and limits the depth and the number of nodes."""

    def compose_node(self, parent, index):
        self._depth = getattr(self, "_depth", 0) + 1
        try:
            if self._depth > MAX_DEPTH:
                raise _TooDeep
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def fetch_flow_collection_start(self, TokenClass):
        # PyYAML's scanner slows down quadratically with open brackets: stop early
        if self.flow_level >= MAX_DEPTH:
            raise _TooDeep
        super().fetch_flow_collection_start(TokenClass)

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue  # merged keys may be overridden, as YAML says
                key = self.construct_object(key_node, deep=deep)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:  # unhashable: SafeConstructor reports it
                    duplicate = False
                if duplicate:
                    raise _DuplicateKey(key, key_node.start_mark.line + 1)
        return super().construct_mapping(node, deep=deep)


class _TooDeep(Exception):
    pass


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _count_nodes(root, source: str, error) -> None:
    """Refuse a composed YAML graph that expands to more than MAX_NODES values.

    An alias is the same node object as its anchor, so each node's expanded size is
    computed once (memoised by identity): the cost is the number of distinct nodes,
    however many times the aliases repeat them. Composition already bounded the depth.
    """
    sizes: dict[int, int] = {}

    def size(node) -> int:
        key = id(node)
        if key not in sizes:
            if isinstance(node, yaml.SequenceNode):
                children = node.value
            elif isinstance(node, yaml.MappingNode):
                children = [n for pair in node.value for n in pair]
            else:
                children = ()
            sizes[key] = min(1 + sum(size(c) for c in children), MAX_NODES + 1)
        return sizes[key]

    if size(root) > MAX_NODES:
        raise error(
            f"{source}: the document holds more than {MAX_NODES} values (aliases "
            "counted each time they are used)"
        )


def load_yaml(text: str, source: str = "<text>", error: type[Exception] = InvalidInputError):
    """Parse YAML text safely; numbers like ``1e-5`` are floats (PyYAML alone reads text).

    Errors (``error``, one line, naming ``source`` and the line): invalid YAML,
    duplicate keys, more than one document, nesting deeper than MAX_DEPTH, and more
    than MAX_NODES values with aliases expanded (counted on the composed graph,
    before it is constructed).
    """
    loader = _Loader(text)
    try:
        root = loader.get_single_node()
        if root is None:
            return None
        _count_nodes(root, source, error)
        data = loader.construct_document(root)
    except _TooDeep:
        raise error(f"{source}: the document nests deeper than {MAX_DEPTH} levels") from None
    except _DuplicateKey as exc:
        key, line = exc.args
        raise error(f"{source}: line {line}: duplicate key {describe_key(key)}") from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = " ".join(str(exc.problem or exc.context or "invalid").split())
        raise error(f"{source}: not valid YAML: {where}{problem}") from None
    except yaml.YAMLError as exc:
        raise error(f"{source}: not valid YAML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise error(f"{source}: the document nests deeper than {MAX_DEPTH} levels") from None
    finally:
        loader.dispose()
    return data
