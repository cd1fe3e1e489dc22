"""Component-wise 3-D algebra shared by the scalar and the batched code paths.

The simulator's inner loop is written once, on *components*: a vector is a tuple of
three entries and a rotation a tuple of nine (row-major), where each entry is either a
Python ``float`` (one vehicle, fast because no array is allocated) or an ndarray of
shape ``(N,)`` (``N`` vehicles, or ``N`` time samples, at once). A *backend* supplies
the few transcendental functions, so that ``math`` serves floats and ``numpy`` serves
arrays; every other operation is plain arithmetic that works on both.

A module of the package's internals shared by vehicle/, control/, sim/ and planning/:
importable as ``quadtraj.vehicle.algebra``, but not part of the user API (not
re-exported by :mod:`quadtraj.vehicle`).
"""

from __future__ import annotations

import math

import numpy as np

__all__: list[str] = []  # nothing here is user API (the names stay importable)


def _clip_scalar(x, lo, hi):
    return lo if x < lo else hi if x > hi else x


class _ScalarBackend:
    """``math`` functions for Python floats."""

    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    sqrt = staticmethod(math.sqrt)
    atan2 = staticmethod(math.atan2)
    asin = staticmethod(math.asin)
    clip = staticmethod(_clip_scalar)
    isfinite = staticmethod(math.isfinite)


class _ArrayBackend:
    """``numpy`` ufuncs for arrays of shape ``(N,)``."""

    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    sqrt = staticmethod(np.sqrt)
    atan2 = staticmethod(np.arctan2)
    asin = staticmethod(np.arcsin)
    clip = staticmethod(np.clip)
    isfinite = staticmethod(np.isfinite)


SCALAR = _ScalarBackend()
ARRAY = _ArrayBackend()


def add(a, b):
    """``a + b`` for 3-vectors given as component tuples."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    """``a - b`` for 3-vectors given as component tuples."""
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(s, a):
    """``s * a`` for a scalar (or per-vehicle array) ``s``."""
    return (s * a[0], s * a[1], s * a[2])


def dot(a, b):
    """Inner product of two 3-vectors."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    """Cross product ``a x b``."""
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def normalize(a, xp):
    """``a / |a|`` and ``|a|``."""
    n = xp.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    return (a[0] / n, a[1] / n, a[2] / n), n


def mat_vec(m, v):
    """``M v`` for a row-major 9-tuple ``M``."""
    return (
        m[0] * v[0] + m[1] * v[1] + m[2] * v[2],
        m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
        m[6] * v[0] + m[7] * v[1] + m[8] * v[2],
    )


def mat_t_vec(m, v):
    """``M^T v`` for a row-major 9-tuple ``M``."""
    return (
        m[0] * v[0] + m[3] * v[1] + m[6] * v[2],
        m[1] * v[0] + m[4] * v[1] + m[7] * v[2],
        m[2] * v[0] + m[5] * v[1] + m[8] * v[2],
    )


def quat_to_matrix(qx, qy, qz, qw):
    """Row-major rotation matrix (body to world) of a unit quaternion ``xyzw``."""
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    return (
        1.0 - 2.0 * (yy + zz),
        2.0 * (xy - wz),
        2.0 * (xz + wy),
        2.0 * (xy + wz),
        1.0 - 2.0 * (xx + zz),
        2.0 * (yz - wx),
        2.0 * (xz - wy),
        2.0 * (yz + wx),
        1.0 - 2.0 * (xx + yy),
    )
