"""Cell-linked list: a uniform grid of cells of size 2h, particles sorted by cell.

Cells are numbered with x fastest (``key = cx + nx (cy + ny cz)``; in 2D ``ny = 1`` and ``cy = 0``),
so the three cells ``cx-1 .. cx+1`` of a row are contiguous: with particles sorted by key and a
prefix table ``start`` (``start[c]`` is the first particle of cell ``c``, ``start[c+1]`` the end),
the neighbours of a particle are 3 contiguous ranges in 2D and 9 in 3D. The grid has one empty
padding cell on every side so that ``cx - 1`` and ``cx + 1`` always exist. Each range is trimmed
to the cells that reach within the support of the particle (:func:`row_cells`): a fifth fewer
candidates in 3D, none lost.

Particles that must not take part (excluded fluid) get the key ``ncells`` and sort to the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit


@dataclass(frozen=True)
class Grid:
    dim: int
    origin: tuple[float, ...]   # lower corner of cell (0, 0, 0), padding included [m]
    cell: float                 # cell size = 2h [m]
    nx: int
    ny: int                     # 1 in 2D
    nz: int

    @property
    def ncells(self) -> int:
        return self.nx * self.ny * self.nz

    @property
    def inv_cell(self) -> float:
        return 1.0 / self.cell


def make_grid(lo, hi, h: float, dim: int) -> Grid:
    """Grid over the domain [lo, hi] with cells of size 2h and one padding cell each side."""
    cell = 2.0 * h
    n = [int(math.ceil((b - a) / cell)) + 2 for a, b in zip(lo, hi)]
    origin = tuple(a - cell for a in lo)
    if dim == 2:
        return Grid(2, (origin[0], 0.0, origin[1]), cell, n[0], 1, n[1])
    return Grid(3, tuple(origin), cell, n[0], n[1], n[2])


@njit(cache=True)
def cell_key(x, y, z, ox, oy, oz, inv_cell, nx, ny, nz):
    """Key of the cell holding (x, y, z), clamped into the padded grid (2D: y = oy = 0, ny = 1)."""
    cx = min(max(int((x - ox) * inv_cell), 1), nx - 2)
    cz = min(max(int((z - oz) * inv_cell), 1), nz - 2)
    cy = 0 if ny == 1 else min(max(int((y - oy) * inv_cell), 1), ny - 2)
    return cx + nx * (cy + ny * cz)


@njit(cache=True, inline="always")
def face_gap2(side, f, cell):
    """Squared distance from a point ``f`` past its cell's lower face (along one axis) to the
    adjacent cell on ``side`` (-1, 0 or +1): ``f``, 0 or ``cell - f``, at least 0 (a point whose
    key was clamped can lie outside its cell)."""
    if side < 0:
        g = max(f, 0.0)
    elif side > 0:
        g = max(cell - f, 0.0)
    else:
        g = 0.0
    return g * g


@njit(cache=True, inline="always")
def row_span(cx, fx, gap2, cell, support2):
    """Cells ``lo .. hi - 1`` of the row ``cx - 1 .. cx + 1`` that can hold a neighbour of a point
    ``fx`` past the lower face of cell ``cx``, with ``gap2`` its squared distance to the row in
    the other axes: a cell whose nearest face is a support away or further is left out, the whole
    row when ``gap2`` is. The range stays contiguous, and what is left out could only hold pairs
    with ``r^2 >= support2``, which the pair loops skip anyway."""
    if gap2 >= support2:
        return cx, cx
    lo = cx - 1 if face_gap2(-1, fx, cell) + gap2 < support2 else cx
    hi = cx + 2 if face_gap2(1, fx, cell) + gap2 < support2 else cx + 1
    return lo, hi


@njit(cache=True, inline="always")
def row_cells(dy, dz, cx, cy, cz, fx, fy, fz, nx, ny, cell, support2):
    """Cell-table indices ``a, b``: the neighbours of a point in cell ``(cx, cy, cz)``, at
    ``(fx, fy, fz)`` past its lower faces, in the row ``(dy, dz)`` are particles
    ``start[a] .. start[b] - 1`` (see :func:`row_span`)."""
    gap2 = face_gap2(dz, fz, cell) + face_gap2(dy, fy, cell)
    lo, hi = row_span(cx, fx, gap2, cell, support2)
    base = nx * ((cy + dy) + ny * (cz + dz))
    return base + lo, base + hi


@njit(cache=True, inline="always")
def key_cell(c, x, y, z, nx, ny, prm):
    """Cell ``(cx, cy, cz)`` of key ``c`` and the offsets of the point ``(x, y, z)`` in it past
    the cell's lower faces (the ``fx, fy, fz`` of :func:`row_cells`; ``prm`` is the run's
    ``Params``)."""
    cx, rest = c % nx, c // nx
    cy, cz = rest % ny, rest // ny
    return (cx, cy, cz, x - prm.ox - cx * prm.cell, y - prm.oy - cy * prm.cell,
            z - prm.oz - cz * prm.cell)


@njit(cache=True, inline="always")
def point_cell(x, y, z, nx, ny, nz, prm):
    """:func:`key_cell` of any point, its cell clamped into the padded grid as by
    :func:`cell_key`."""
    c = cell_key(x, y, z, prm.ox, prm.oy, prm.oz, prm.inv_cell, nx, ny, nz)
    return key_cell(c, x, y, z, nx, ny, prm)


@njit(cache=True)
def compute_keys(pos, first, last, status, ox, oy, oz, inv_cell, nx, ny, nz, ncells, keys):
    """Cell key of particles ``first..last``; particles with a nonzero status get ``ncells``."""
    dim = pos.shape[0]
    for i in range(first, last):
        if status[i - first] != 0:
            keys[i] = ncells
        else:
            y = pos[1, i] if dim == 3 else 0.0
            keys[i] = cell_key(pos[0, i], y, pos[dim - 1, i], ox, oy, oz, inv_cell, nx, ny, nz)


@njit(cache=True)
def counting_sort(keys, first, last, ncells, order, start):
    """Stable counting sort of ``keys[first:last]``: ``order`` receives source indices and
    ``start`` (size ``ncells + 2``) the prefix table, offset by ``first``. Returns the number of
    particles with a key below ``ncells`` (the active ones)."""
    for c in range(ncells + 2):
        start[c] = 0
    for i in range(first, last):
        start[keys[i] + 1] += 1
    start[0] = first
    for c in range(ncells + 1):
        start[c + 1] += start[c]
    fill = start.copy()
    for i in range(first, last):
        k = keys[i]
        order[fill[k] - first] = i
        fill[k] += 1
    return start[ncells] - first


@njit(cache=True)
def permute_rows(arr, order, first):
    """Reorder columns ``first .. first+len(order)`` of a (d, n) array by ``order`` (absolute)."""
    tmp = np.empty(order.size, arr.dtype)
    for d in range(arr.shape[0]):
        for k in range(order.size):
            tmp[k] = arr[d, order[k]]
        for k in range(order.size):
            arr[d, first + k] = tmp[k]


@njit(cache=True)
def permute(arr, order, first):
    tmp = np.empty(order.size, arr.dtype)
    for k in range(order.size):
        tmp[k] = arr[order[k]]
    for k in range(order.size):
        arr[first + k] = tmp[k]


def brute_force_pairs(points: np.ndarray, radius: float) -> set[tuple[int, int]]:
    """All pairs i < j closer than ``radius`` by direct comparison (reference for tests)."""
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
    i, j = np.nonzero(np.triu(d < radius, k=1))
    return set(zip(i.tolist(), j.tolist()))


class _Frame(NamedTuple):
    """The grid constants the cell helpers read from ``Params``."""
    ox: float
    oy: float
    oz: float
    cell: float
    inv_cell: float


@njit(cache=True)
def _grid_pairs(pos, keys, start, nx, ny, frame, radius2, out_i, out_j):
    """Pairs ``i < j`` within the radius, walking the cell rows as the engine's loops do."""
    dim = pos.shape[0]
    n = 0
    dy0, dy1 = (-1, 2) if ny > 1 else (0, 1)
    for i in range(pos.shape[1]):
        y = pos[1, i] if dim == 3 else 0.0
        cx, cy, cz, fx, fy, fz = key_cell(keys[i], pos[0, i], y, pos[dim - 1, i], nx, ny,
                                          frame)
        for dz in range(-1, 2):
            for dy in range(dy0, dy1):
                a, b = row_cells(dy, dz, cx, cy, cz, fx, fy, fz, nx, ny, frame.cell, radius2)
                for j in range(start[a], start[b]):
                    if j <= i:
                        continue
                    r2 = 0.0
                    for d in range(dim):
                        r2 += (pos[d, i] - pos[d, j]) ** 2
                    if r2 < radius2:
                        out_i[n] = i
                        out_j[n] = j
                        n += 1
    return n


def grid_pairs(points: np.ndarray, radius: float, lo, hi) -> set[tuple[int, int]]:
    """Pairs closer than ``radius`` found through the cell-linked list (cell size = radius),
    returned in the caller's numbering (used by tests against :func:`brute_force_pairs`)."""
    n, dim = points.shape
    grid = make_grid(lo, hi, 0.5 * radius, dim)
    pos = np.ascontiguousarray(points.T)
    keys = np.empty(n, np.int64)
    o = grid.origin
    compute_keys(pos, 0, n, np.zeros(n, np.int8), o[0], o[1], o[2], grid.inv_cell,
                 grid.nx, grid.ny, grid.nz, grid.ncells, keys)
    order = np.empty(n, np.int64)
    start = np.empty(grid.ncells + 2, np.int64)
    counting_sort(keys, 0, n, grid.ncells, order, start)
    spos, skeys = np.ascontiguousarray(pos[:, order]), keys[order]
    cap = n * 64 + 16
    oi, oj = np.empty(cap, np.int64), np.empty(cap, np.int64)
    frame = _Frame(o[0], o[1], o[2], grid.cell, grid.inv_cell)
    m = _grid_pairs(spos, skeys, start, grid.nx, grid.ny, frame, radius * radius, oi, oj)
    a, b = order[oi[:m]], order[oj[:m]]
    return set(zip(np.minimum(a, b).tolist(), np.maximum(a, b).tolist()))
