"""The buffer particles of open boundaries: layers behind each zone's face, on the fluid's
lattice spacing (:mod:`engine.case.open_boundaries`)."""

from __future__ import annotations

import numpy as np

from engine.case import Case, CaseError
from engine.case.open_boundaries import buffer_layers
from engine.geometry.regions import TOL


def zone_points(case: Case, zone) -> np.ndarray:
    """Buffer points of one zone: cell centres of the face at spacing dp, repeated in layers
    (k + 1/2) dp behind it, in the case's axes."""
    dim, dp = case.dimension, case.dp
    o, n, e1, e2, _ = zone.frame(dim)
    n1, n2 = zone.rows(dim, dp)
    a = (np.arange(n1) + 0.5) * dp
    b = (np.arange(n2) + 0.5) * dp if dim == 3 else np.zeros(1)
    c = -(np.arange(buffer_layers(case)) + 0.5) * dp
    A, B, C = np.meshgrid(a, b, c, indexing="ij")
    pts = o + A.reshape(-1, 1) * e1 + B.reshape(-1, 1) * e2 + C.reshape(-1, 1) * n
    return pts[:, [0, 2]] if dim == 2 else pts


def buffer_points(case: Case, regions) -> tuple[np.ndarray, np.ndarray]:
    """All buffer points and their zone (1-based, 0 is fluid); refuses a buffer that cuts a
    solid (a point nearer to it than dp/2, where the fluid would not be either)."""
    dim, dp = case.dimension, case.dp
    if case.open_boundaries is None:
        return np.zeros((0, dim)), np.zeros(0, np.int16)
    pts, zone, errors = [], [], []
    for k, z in enumerate(case.open_boundaries.zones):
        p = zone_points(case, z)
        clear = np.ones(len(p), bool)
        for r in regions:
            clear &= r.distance(p, dp) >= (0.5 - TOL) * dp
        if not clear.all():
            errors.append({"field": f"open_boundaries.zones[{k}]",
                           "message": f"its buffer cuts a solid ({int((~clear).sum())} of its "
                                      f"{len(p)} particles lie in or against one): move the "
                                      "face or the solid"})
        pts.append(p)
        zone.append(np.full(len(p), k + 1, np.int16))
    if errors:
        raise CaseError(errors)
    return np.concatenate(pts), np.concatenate(zone)


def outside_buffers(case: Case, pts: np.ndarray) -> np.ndarray:
    """True for the points not in any zone's buffer (behind its face, within its sides): the
    fluid fill keeps only those (the buffer particles stand there; the wall packing can push
    fluid points through a face)."""
    keep = np.ones(len(pts), bool)
    if case.open_boundaries is None or not len(pts):
        return keep
    dim = case.dimension
    p3 = np.column_stack([pts[:, 0], np.zeros(len(pts)), pts[:, 1]]) if dim == 2 else pts
    for z in case.open_boundaries.zones:
        o, n, e1, e2, (l1, l2) = z.frame(dim)
        d = p3 - o
        s, a, b = d @ n, d @ e1, d @ e2
        inside = (s < 0) & (a >= 0) & (a < l1) & ((b >= 0) & (b < l2) if dim == 3 else True)
        keep &= ~inside
    return keep
