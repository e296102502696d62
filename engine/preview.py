"""A picture of a case's particles for a person to look at before a run (``sph check --preview``).

Boundary particles are coloured by their layer (0 next to the fluid), fluid particles are light
blue, probes are marked, and where mDBC normals exist the direction from a subsample of the
first-layer particles to their interface points is drawn as short arrows. 2D: one x-z view. 3D: a
perspective view, cut away in front of the domain's mid-plane y = y_c so that the fluid and the
wall layers show, beside an x-z section: the one lattice layer of particles nearest y = y_c. At
most ``MAX_POINTS`` particles are drawn (a random, reproducible subsample; the title says so).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from engine.geometry import BOUNDARY, FLUID

MAX_POINTS = 200_000          # drawn in all; a 3D view's scatter takes a share of these
MAX_POINTS_3D_VIEW = 60_000   # matplotlib's 3D scatter depth-sorts every point
MAX_ARROWS = 300
FLUID_COLOUR = "#7fb3f5"


def _subsample(idx: np.ndarray, n: int, rng) -> np.ndarray:
    return idx if len(idx) <= n else np.sort(rng.choice(idx, n, replace=False))


def _marker_size(ax_width_in: float, span: float, dp: float) -> float:
    """Scatter size (points^2) for a marker about one spacing wide, within readable limits."""
    return float(np.clip((72.0 * ax_width_in * dp / max(span, dp)) ** 2, 0.05, 30.0))


def _probe_marks(case):
    """(x, z) of point probes and x of water-height gauges, for the side view."""
    points = [(p.position[0], p.position[-1]) for p in case.probes
              if getattr(p, "position", None) is not None and p.type != "water_height"]
    gauges = [p.position[0] for p in case.probes if p.type == "water_height"]
    return points, gauges


def write_preview(case, pset, path) -> Path:
    """Draw ``pset`` (the particles of ``case``) into the PNG ``path``; returns the path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap

    rng = np.random.default_rng(0)
    dim, dp = case.dimension, case.dp
    pos = pset.position
    bidx, fidx = np.nonzero(pset.kind == BOUNDARY)[0], np.nonzero(pset.kind == FLUID)[0]
    nb, nf = len(bidx), len(fidx)
    share = MAX_POINTS * nb / max(nb + nf, 1)
    bdraw = _subsample(bidx, int(np.ceil(share)), rng)
    fdraw = _subsample(fidx, MAX_POINTS - len(bdraw), rng)
    layer = (pset.layer if pset.layer is not None else np.zeros(nb, np.uint8)).astype(int)
    nlayers = max(int(layer.max()) + 1 if nb else 1, case.boundary_layers)
    cmap = ListedColormap(plt.get_cmap("autumn" if nlayers > 1 else "gray")(
        np.linspace(0.0, 0.85, nlayers)))
    norm = BoundaryNorm(np.arange(nlayers + 1) - 0.5, nlayers)
    arrows = np.zeros(0, int)
    if pset.normal is not None and nb:
        arrows = _subsample(np.nonzero(layer[:nb] == 0)[0], MAX_ARROWS, rng)

    lo, hi = (np.asarray(b, float) for b in case.domain_bounds())
    drawn = len(bdraw) + len(fdraw)
    title = (f"{case.name}: {nf:,} fluid + {nb:,} boundary particles "
             f"({case.boundary_layers} layers), dp = {dp:g} m, {case.physics.boundary}"
             + (f"; {drawn:,} drawn" if drawn < nb + nf else ""))

    if dim == 3:     # the section: the fullest particle layer within dp of the mid-plane
        yc = 0.5 * (lo[1] + hi[1])
        ys, n = np.unique(np.round(pos[np.abs(pos[:, 1] - yc) <= dp, 1] / (1e-6 * dp)),
                          return_counts=True)
        y0 = ys[np.argmax(n)] * 1e-6 * dp if len(ys) else yc
        near = np.abs(pos[:, 1] - y0) < 0.5 * dp
        sec_arrows = np.zeros(0, int)
        if pset.normal is not None and nb:
            sec_arrows = _subsample(np.nonzero((layer[:nb] == 0) & near[:nb])[0], MAX_ARROWS, rng)
        section = bdraw[near[bdraw]], fdraw[near[fdraw]], sec_arrows
        cut = bdraw[pos[bdraw, 1] >= y0 - 0.5 * dp], fdraw
    else:
        section = bdraw, fdraw, arrows

    def side(ax, width_in):
        """The x-z view (2D: the case itself; 3D: the section)."""
        bdraw, fdraw, arrows = section
        s = _marker_size(width_in, hi[0] - lo[0], dp)
        ax.scatter(pos[fdraw, 0], pos[fdraw, -1], s=s, c=FLUID_COLOUR, linewidths=0,
                   label="fluid", rasterized=True)
        sc = ax.scatter(pos[bdraw, 0], pos[bdraw, -1], s=s, c=layer[bdraw], cmap=cmap,
                        norm=norm, linewidths=0, rasterized=True)
        if len(arrows):
            n = pset.normal[arrows]
            u = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300) * 1.5 * dp
            ax.quiver(pos[arrows, 0], pos[arrows, -1], u[:, 0], u[:, -1], angles="xy",
                      scale_units="xy", scale=1, width=0.002, color="k",
                      label="normal, layer 0 to the wall surface")
        points, gauges = _probe_marks(case)
        for x in gauges:
            ax.axvline(x, color="#8250df", lw=1, ls="--")
        if points:
            ax.plot(*np.array(points).T, "o", ms=5, mfc="none", mec="#d1242f", label="probe")
        ax.add_patch(plt.Rectangle((lo[0], lo[-1]), hi[0] - lo[0], hi[-1] - lo[-1], fill=False,
                                   ls=":", ec="#5f6b78", label="domain"))
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
        ax.legend(loc="upper right", fontsize=7)
        return sc

    if dim == 2:
        fig, ax = plt.subplots(figsize=(11, 6.5))
        sc = side(ax, 9.0)
        axes = [ax]
    else:
        fig = plt.figure(figsize=(15, 6.5))
        fig.subplots_adjust(wspace=0.25)
        ax3 = fig.add_subplot(1, 2, 1, projection="3d")
        nb3 = len(cut[0])
        b3 = _subsample(cut[0], int(MAX_POINTS_3D_VIEW * nb3 / max(nb3 + len(cut[1]), 1)), rng)
        f3 = _subsample(cut[1], MAX_POINTS_3D_VIEW - len(b3), rng)
        arrows = arrows[pos[arrows, 1] >= y0 - 0.5 * dp]
        s3 = _marker_size(5.0, float(np.max(hi - lo)), dp)
        ax3.computed_zorder = False     # the cut-away walls lie behind the fluid: fluid on top
        ax3.scatter(*pos[b3].T, s=s3, c=layer[b3], cmap=cmap, norm=norm, linewidths=0, zorder=1)
        ax3.scatter(*pos[f3].T, s=s3, c=FLUID_COLOUR, alpha=0.6, linewidths=0, zorder=2)
        if len(arrows):
            n = pset.normal[arrows]
            u = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300) * 1.5 * dp
            ax3.quiver(*pos[arrows].T, *u.T, color="k", linewidth=0.6, zorder=3)
        ax3.set_box_aspect(np.maximum(hi - lo, dp))
        ax3.set_xlabel("x [m]")
        ax3.set_ylabel("y [m]")
        ax3.set_zlabel("z [m]")
        ax3.view_init(elev=25, azim=-60)
        ax3.set_title(f"cut away in front of y = {y0:.4g} m", fontsize=9)
        ax = fig.add_subplot(1, 2, 2)
        sc = side(ax, 6.0)
        ax.set_title(f"section at y = {y0:.4g} m (one particle layer)", fontsize=9)
        axes = [ax3, ax]
    bar = fig.colorbar(sc, ax=axes, shrink=0.8, ticks=range(nlayers), pad=0.02)
    bar.set_label("boundary layer (0 next to the fluid)")
    fig.suptitle(title, fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
