"""Prescribed motion of solids: each moving solid's pose and velocity at a time, exactly.

A pose maps a boundary particle's reference position ``r0`` (where the case put it) to
``r = r0 + (R - I)(r0 - c) + d`` with ``R`` the rotation about the axis point ``c`` and ``d`` the
translation; its velocity is ``w x (r - c - d) + v`` (``w`` the angular velocity, ``v`` the
translation's) and its mDBC normal turns with it, ``n = R n0``. Written with ``R - I`` so that a
motion at rest moves nothing by even a rounding error.

Values come from the case's series (linear interpolation, so the velocity is the slope of the
segment: exact for the motion as given, not a difference of positions) or sinusoids, times the
start/ramp factor of :mod:`engine.case.motion`. Poses are packed per solid into rows of
POSE_SIZE numbers for the kernels: ``R`` (3x3, row-major), ``c``, ``d``, ``w``, ``v``; 2D uses the
(x, z) components of the 3D ones.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from engine.case import Case, RotationMotion

POSE_SIZE = 21


def _series(series, t: float) -> tuple[float, float]:
    """Value and slope of a linearly interpolated series at ``t``."""
    ts, vs = series.time, series.value
    # bisect on the case's list: numpy would convert all of it (7,600 samples) on every call.
    k = min(max(bisect.bisect_right(ts, t) - 1, 0), len(ts) - 2)
    slope = (vs[k + 1] - vs[k]) / (ts[k + 1] - ts[k])
    return series.scale * (vs[k] + slope * (t - ts[k])), series.scale * slope


def _ramp(motion, t: float) -> tuple[float, float]:
    """Start/ramp factor and its rate at ``t``."""
    s = t - motion.start
    if s < 0:
        return 0.0, 0.0
    if motion.ramp <= 0 or s >= motion.ramp:
        return 1.0, 0.0
    x = math.pi * s / motion.ramp
    return 0.5 * (1.0 - math.cos(x)), 0.5 * math.pi / motion.ramp * math.sin(x)


def motion_value(motion, t: float) -> tuple[float, float]:
    """The motion's angle [rad] or displacement [m] at ``t``, and its rate."""
    if motion.sinusoid is not None:
        sn = motion.sinusoid
        w = 2.0 * math.pi / sn.period
        arg = w * (t - motion.start) + sn.phase
        base, rate = sn.amplitude * math.sin(arg), sn.amplitude * w * math.cos(arg)
    else:
        base, rate = _series(motion.angle if isinstance(motion, RotationMotion)
                             else motion.displacement, t)
    f, df = _ramp(motion, t)
    value, rate = f * base, f * rate + df * base
    if isinstance(motion, RotationMotion) and motion.angle_units == "deg":
        value, rate = math.radians(value), math.radians(rate)
    return value, rate


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _point3(dim: int, p) -> np.ndarray:
    return np.array([p[0], 0.0, p[1]]) if dim == 2 else np.asarray(p, float)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Right-handed rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                  [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def pose_row(motion, dim: int, t: float) -> np.ndarray:
    """The packed pose (see module docstring) of ``motion`` at ``t``."""
    value, rate = motion_value(motion, t)
    row = np.zeros(POSE_SIZE)
    if isinstance(motion, RotationMotion):
        # In 2D a positive angle turns +x towards +z: a right-handed turn about -y.
        axis = _unit(motion.axis_direction) if dim == 3 else np.array([0.0, -1.0, 0.0])
        row[0:9] = _rotation(axis, value).ravel()
        row[9:12] = _point3(dim, motion.axis_point)
        row[15:18] = rate * axis
    else:
        direction = _unit(_point3(dim, motion.direction)) if dim == 2 else _unit(motion.direction)
        row[0:9] = np.eye(3).ravel()
        row[12:15] = value * direction
        row[18:21] = rate * direction
    return row


def carried(row: np.ndarray, r0: np.ndarray) -> np.ndarray:
    """Points ``r0`` (rows of x, y, z) of a solid at the packed pose ``row``:
    ``r0 + (R - I)(r0 - c) + d``, as the boundary particles are placed."""
    rot, centre, shift = row[0:9].reshape(3, 3), row[9:12], row[12:15]
    return r0 + (r0 - centre) @ (rot - np.eye(3)).T + shift


SWEEP_SAMPLES = 2001


def swept_bounds(motion, dim: int, lo, hi, t_end: float) -> tuple[list, list]:
    """Bounds of the box [lo, hi] carried by ``motion`` over [0, t_end]: its corners at
    SWEEP_SAMPLES poses (a box's image is the hull of its corners' images; between samples a
    rotation moves a corner by at most its reach times the squared angle step over 8)."""
    corners = np.array(np.meshgrid(*[(a, b) for a, b in zip(lo, hi)])).reshape(dim, -1).T
    r0 = np.array([_point3(dim, c) for c in corners])
    out_lo, out_hi = np.full(3, np.inf), np.full(3, -np.inf)
    for t in np.linspace(0.0, t_end, SWEEP_SAMPLES):
        r = carried(pose_row(motion, dim, float(t)), r0)
        out_lo, out_hi = np.minimum(out_lo, r.min(axis=0)), np.maximum(out_hi, r.max(axis=0))
    keep = [0, 2] if dim == 2 else [0, 1, 2]
    return out_lo[keep].tolist(), out_hi[keep].tolist()


class SolidMotions:
    """The moving solids of a case: their poses at a time, and the fastest wall speed."""

    def __init__(self, case: Case, reference: np.ndarray, solid_of: np.ndarray):
        self.case = case
        self.moving = [k for k, s in enumerate(case.geometry.solids) if s.motion is not None]
        dim = case.dimension
        # Farthest particle of each moving solid from its axis point (its rotation's reach).
        self.reach = np.zeros(len(case.geometry.solids))
        for k in self.moving:
            m = case.geometry.solids[k].motion
            pts = reference[solid_of == k]
            if isinstance(m, RotationMotion) and len(pts):
                centre = np.asarray(m.axis_point, float)
                self.reach[k] = np.linalg.norm(pts - centre[:dim], axis=1).max()

    def poses(self, t: float) -> np.ndarray:
        """``(n_solids, POSE_SIZE)``: the pose of every solid at ``t`` (identity if fixed)."""
        out = np.zeros((len(self.case.geometry.solids), POSE_SIZE))
        out[:, 0:9] = np.eye(3).ravel()
        for k in self.moving:
            out[k] = pose_row(self.case.geometry.solids[k].motion, self.case.dimension, t)
        return out

    def wall_speed(self, poses: np.ndarray) -> float:
        """An upper bound of any wall particle's speed for the poses (for the time step)."""
        omega = np.linalg.norm(poses[:, 15:18], axis=1)
        return float(np.max(omega * self.reach + np.linalg.norm(poses[:, 18:21], axis=1),
                            initial=0.0))
