"""mDBC normals: the interface point of each boundary particle, and the vector to it."""

from __future__ import annotations

import numpy as np

from engine.geometry.facets import Facets
from engine.geometry.regions import TOL

CORNER_REACH = 1.8  # a right-angled vertex is sqrt(3) = 1.73 times the face distance away


def interface_points(facets: Facets, points: np.ndarray, dp: float, chunk: int = 20000):
    """Closest wetted-surface point of each boundary particle (the paper's interface point).

    Where two or three facets are equally close and their planes meet, the point is where they
    meet (the corner point): an edge or a vertex. A corner farther than 1.8 times the distance
    (an edge sharper than 67 degrees) is not used: the nearest face is, as in DualSPHysics.
    Mesh triangles give their exact closest point (on a face, an edge or a vertex: at a concave
    edge the edge itself, the corner point of Fig. 1c) where it is nearer than every row's.
    Returns ``(interface, distance)``.
    """
    n, dim = points.shape
    out = np.full_like(points, np.nan)
    dist = np.full(n, np.inf)
    tol = 1e3 * TOL * dp
    plane = np.unique(np.round(np.column_stack([facets.normal, facets.offset]), 9), axis=0,
                      return_inverse=True)[1].ravel()
    for s in range(0, n if len(facets.a) else 0, chunk):
        p = points[s:s + chunk]
        feet = facets.foot_points(p)
        d = np.linalg.norm(feet - p[:, None, :], axis=2)
        order = np.argsort(d, axis=1)
        best = order[:, 0]
        rows = np.arange(len(p))
        foot = feet[rows, best]
        dmin = d[rows, best]
        # Pieces of one face (split where other solids cover it) are one plane: only points
        # tied between two planes or more are corners.
        tied = d - dmin[:, None] < tol
        corner = (np.where(tied, plane, -1).max(axis=1)
                  != np.where(tied, plane, len(plane)).min(axis=1))
        for i in np.nonzero(corner)[0]:
            ties = [m for m in order[i] if d[i, m] - dmin[i] < tol]
            planes = np.unique(np.round(np.column_stack(
                [facets.normal[ties], facets.offset[ties]]), 9), axis=0)
            if len(planes) < 2:
                continue
            normals, offsets = planes[:, :dim], planes[:, dim]
            if len(planes) > dim or np.linalg.matrix_rank(normals, tol=1e-9) < len(planes):
                continue  # parallel facets (a thin plate's two sides): keep the first
            gram = normals @ normals.T
            corner = p[i] - normals.T @ np.linalg.solve(gram, normals @ p[i] - offsets)
            if np.linalg.norm(corner - p[i]) <= CORNER_REACH * dmin[i] + tol:
                foot[i] = corner
        out[s:s + chunk] = foot
        dist[s:s + chunk] = dmin
    for _, mesh in facets.meshes:
        d, _, foot = mesh.closest(points)
        closer = d < dist - tol
        out[closer], dist[closer] = foot[closer], d[closer]
    return out, dist




def mdbc_normals(bpos, iface) -> np.ndarray:
    """Vector from each boundary particle to its interface point; the ghost is ``r_b + 2 n``."""
    return iface - bpos
