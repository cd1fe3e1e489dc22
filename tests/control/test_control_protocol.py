"""The built-in controllers satisfy the Controller protocol, statically and at run time.

mypy checks this file too (``[tool.mypy] files`` in pyproject.toml, run by ``make test``):
the annotated assignments below fail the type check if a built-in controller stops
matching the protocol, and the ``type: ignore`` on the counter-example fails it (as an
unused ignore) if the protocol stops rejecting an object without ``command``.
"""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from quadtraj import Controller, GeometricController, PDController

# static: checked by mypy, not by pytest
_PD: Controller = PDController()
_PD_TILT: Controller = PDController(tilt_compensation=True)
_GEOMETRIC: Controller = GeometricController()


@dataclass(frozen=True)
class _NamedOnly:
    """Has the protocol's ``name`` but no ``command``: not a controller."""

    name: str = "named only"


_NOT_A_CONTROLLER: Controller = _NamedOnly()  # type: ignore[assignment]


@pytest.mark.parametrize("controller", [_PD, _PD_TILT, _GEOMETRIC], ids=lambda c: c.name)
def test_builtin_controllers_are_controllers_at_run_time(controller: Controller) -> None:
    assert isinstance(controller, Controller)
    assert isinstance(controller.name, str) and controller.name
    assert callable(controller.command)


def test_an_object_without_command_is_not_a_controller() -> None:
    assert not isinstance(_NOT_A_CONTROLLER, Controller)
    assert not isinstance(object(), Controller)


def test_the_frozen_controllers_keep_their_name_read_only() -> None:
    with pytest.raises(AttributeError):
        _PD.name = "renamed"  # type: ignore[misc]
