"""What the command line prints and how it ends: exit codes, output, one-line messages."""

from __future__ import annotations

import argparse
import os
import sys

from .._json import dumps_strict

EXIT_OK, EXIT_CHECK_FAILED, EXIT_ERROR = 0, 1, 2


EXIT_CODES = {
    EXIT_OK: "ok: the result passed its check",
    EXIT_CHECK_FAILED: "the result fails its check (a hoop missed, a limit violated, a flight "
    "diverged or crashed); files and summary are still written",
    EXIT_ERROR: "bad usage or bad input, or an export refused by the limits (one line on stderr)",
}
"""Exit code -> meaning, as in ``quadtraj --help``."""


class CliParser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr and exit code 2."""

    def error(self, message: str):
        self.exit(EXIT_ERROR, f"{self.prog}: error: {message}\n")


class Output:
    """Where text goes: results on stdout, progress on stderr."""

    def __init__(self, args) -> None:
        self.json = getattr(args, "json", False)
        self.quiet = getattr(args, "quiet", False)

    def progress(self, text: str) -> None:
        if not self.quiet:
            print(text, file=sys.stderr, flush=True)

    def emit(self, data: dict, lines: list[str]) -> None:
        if self.json:
            print(dumps_strict(data, indent=1))
        else:
            print("\n".join(lines))


def vec(values, digits: int = 4) -> str:
    return "[" + ", ".join(f"{float(v):.{digits}g}" for v in values) + "]"


#: Library words in error messages and what a command-line user writes instead.
_CLI_WORDS = (
    ("pass capacity='warn' to write it anyway", "pass --capacity warn to write it anyway"),
    (
        "pass outside='hold' to hold the final position, or a shorter `duration`",
        "set simulation.outside: hold in the mission, or a shorter simulation.duration",
    ),
    ("`min_duration`", "timing.min_duration (or timing.bounds)"),
    ("`max_duration`", "timing.max_duration (or timing.bounds)"),
    ("`time_weight`", "timing.k_tau"),
    ("`total_duration`", "timing.tf"),
    ("`control_rate`", "simulation.control_rate_hz"),
    ("`integration_step`", "simulation.integration_step"),
    ("`duration`", "simulation.duration"),
    ("`rate_hz`", "--rate"),
    ("`yaw_if_missing`", "--yaw"),
    ("`capacity`", "--capacity"),
)


def cli_words(exc: BaseException) -> str:
    """One line: the message with the library's keyword names replaced by flags and keys."""
    text = " ".join(str(exc).split())
    for library, cli in _CLI_WORDS:
        text = text.replace(library, cli)
    return text


def silence_stdout() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real file descriptor (in process)
        pass


def file_backend() -> None:
    """Draw into files: matplotlib's Agg backend unless MPLBACKEND chooses another."""
    if "MPLBACKEND" not in os.environ:
        import matplotlib

        matplotlib.use("Agg")


def one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"quadtraj: warning: {' '.join(str(message).split())}", file=sys.stderr)
