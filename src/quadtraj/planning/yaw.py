"""Waypoint yaw: the shortest turn between consecutive headings.

Yaw is an angle, so ``3.0`` and ``3.0 - 2 pi`` are the same heading; but a polynomial
through the yaws ``[3.0, -3.0]`` spins 6.0 rad the long way round, where a turn of
``2 pi - 6.0 = 0.28`` rad reaches the same heading. :func:`unwrap_yaw` adds multiples
of ``2 pi`` to every yaw after the first so that each step between consecutive
waypoints lies in ``[-pi, pi]``: the headings are unchanged, the turns are the
shortest. A step of exactly ``pi`` (either way is as short) is kept as given.
Missions apply it by default (``yaw_policy: shortest``; ``as_given`` plans the yaws
as written and warns about steps over ``pi``).

>>> import numpy as np
>>> from quadtraj import unwrap_yaw
>>> np.round(unwrap_yaw([3.0, -3.0, 3.0]), 4).tolist()
[3.0, 3.2832, 3.0]
"""

from __future__ import annotations

import numpy as np

from .._checks import as_float_array

__all__ = ["YAW_POLICIES", "long_yaw_steps", "unwrap_yaw"]

YAW_POLICIES = ("shortest", "as_given")
"""Mission yaw policies: the shortest turn between waypoints, or the yaws as written."""


def _yaw_vector(yaw, name: str) -> np.ndarray:
    return as_float_array(name, yaw, shape=(None,))


def unwrap_yaw(yaw) -> np.ndarray:
    """Yaws (rad) with every step between consecutive ones in ``[-pi, pi]``.

    Parameters
    ----------
    yaw : array_like, shape (n,)
        Waypoint yaws, rad.

    Returns
    -------
    ndarray, shape (n,)
        ``yaw[0]`` unchanged, each later yaw shifted by a multiple of ``2 pi`` so that
        the turn from its predecessor is the shortest (same headings).
    """
    y = _yaw_vector(yaw, "yaw")
    step = np.diff(y)
    short = step - 2 * np.pi * np.round(step / (2 * np.pi))
    # keep a step of exactly +-pi as given (both ways are as short)
    short = np.where(np.isclose(np.abs(step), np.pi, rtol=0, atol=1e-12), step, short)
    return np.concatenate([y[:1], y[0] + np.cumsum(short)])


def long_yaw_steps(yaw) -> np.ndarray:
    """Indices ``i`` whose step ``yaw[i+1] - yaw[i]`` exceeds ``pi`` in magnitude, rad.

    Parameters
    ----------
    yaw : array_like, shape (n,)
        Waypoint yaws, radians.

    Returns
    -------
    ndarray of int
    """
    y = _yaw_vector(yaw, "yaw")
    return np.flatnonzero(np.abs(np.diff(y)) > np.pi * (1 + 1e-12))
