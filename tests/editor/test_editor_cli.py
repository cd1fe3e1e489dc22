"""``quadtraj edit`` on the command line: options, the install hint, refusing bad input."""

from __future__ import annotations

import sys

import pytest

from quadtraj.cli import main


def test_edit_help_names_the_options(capsys):
    assert main(["edit", "--help"]) == 0
    text = capsys.readouterr().out
    for flag in ("--port", "--host", "--no-open", "--output"):
        assert flag in text


def test_edit_without_viser_gives_the_install_hint(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "viser", None)  # import viser now fails
    assert main(["edit", "--no-open"]) == 2
    err = capsys.readouterr().err
    assert "pip install 'quadtraj[editor]'" in err
    assert err.count("\n") == 1


def test_edit_refuses_a_bad_port_and_output(tmp_path, capsys):
    pytest.importorskip("viser", reason="the editor extra (viser) is not installed")
    assert main(["edit", "--no-open", "--port", "70000"]) == 2
    assert "`port` must be an integer in [0, 65535]; got 70000" in capsys.readouterr().err
    assert main(["edit", "--no-open", "-o", str(tmp_path / "m.txt")]) == 2
    assert "--output must end in .yaml, .yml or .json" in capsys.readouterr().err
