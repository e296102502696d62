"""Body-fitted wall layers: the SPHERIC 2 obstacle and the still-water wedge, drawn and measured.

Prints, for the SPHERIC 2 obstacle at dp = 0.04 m and h/dp = 2 (four layers), how far its outer
layer lies behind each face (dp/2 by construction) and how far its interface points lie from the
box's faces (0); writes a picture of the particle layers and their mDBC normals in a slice through
the obstacle, and of the wedge with the packed fluid beside it, to docs/body_fitted_layers.png.

    python bench/body_fitted_layers.py [--out docs]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._common import preset_case  # noqa: E402
from engine.geometry import build_particles  # noqa: E402


def obstacle_figures(case, p):
    nb = p.n_boundary
    box = case.geometry.solids[1]
    lo, hi = np.array(box.min), np.array(box.max)
    sel = p.solid[:nb] == 1
    b, iface = p.position[:nb][sel], p.position[:nb][sel] + p.normal[sel]
    off_face = np.min(np.abs(np.concatenate([iface - lo, hi - iface], axis=1)), axis=1)
    print(f"SPHERIC 2 obstacle, dp = {case.dp} m: {sel.sum()} particles in "
          f"{case.boundary_layers} layers")
    own = p.facets.normal[p.facets.solid == 1]
    for axis, name in enumerate("xyz"):
        for face, value, sign in (("low", lo[axis], -1.0), ("high", hi[axis], 1.0)):
            if not np.any(own[:, axis] == sign):
                print(f"  the {face} {name} face is covered (by the floor): no layers of its own")
                continue
            gap = np.abs(b[:, axis] - value).min()
            print(f"  outer layer behind the {face} {name} face: {gap:.6f} m "
                  f"({gap / case.dp:.3f} dp)")
    print(f"  largest distance of an interface point from a box face: {off_face.max():.2e} m")


def draw(obstacle, p_obs, wedge, p_wedge, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(14, 5.5))
    ax = axes[0]
    nb = p_obs.n_boundary
    b, n = p_obs.position[:nb], p_obs.normal
    y = 0.471
    sel = (np.abs(b[:, 1] - y) < 0.5 * obstacle.dp) & (b[:, 0] > 0.5) & (b[:, 0] < 1.0) \
        & (b[:, 2] < 0.3)
    ax.scatter(b[sel, 0], b[sel, 2], s=14, c=np.where(p_obs.solid[:nb][sel] == 1, "C3", "C0"))
    ax.quiver(b[sel, 0], b[sel, 2], n[sel, 0], n[sel, 2], angles="xy", scale_units="xy",
              scale=1, width=0.003)
    box = obstacle.geometry.solids[1]
    ax.add_patch(plt.Rectangle((box.min[0], box.min[2]), box.max[0] - box.min[0],
                               box.max[2] - box.min[2], fill=False, ec="k", lw=1.5))
    ax.axhline(0.0, color="k", lw=1.5)
    ax.set_title(f"SPHERIC 2 obstacle (red) and tank floor, y = {y} m, dp = {obstacle.dp} m:\n"
                 "layers dp/2 + k dp behind each face; arrows: particle to interface point")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax = axes[1]
    nb = p_wedge.n_boundary
    b, n, f = p_wedge.position[:nb], p_wedge.normal, p_wedge.position[nb:]
    sel = (b[:, 0] > 0.85) & (b[:, 0] < 1.55)
    ax.scatter(b[sel, 0], b[sel, 1], s=10, c=np.where(p_wedge.solid[:nb][sel] == 1, "C3", "C0"))
    ax.quiver(b[sel, 0], b[sel, 1], n[sel, 0], n[sel, 1], angles="xy", scale_units="xy",
              scale=1, width=0.002)
    fs = (f[:, 0] > 0.85) & (f[:, 0] < 1.55) & (f[:, 1] < 0.36)
    ax.scatter(f[fs, 0], f[fs, 1], s=8, c="C9")
    verts = np.array(wedge.geometry.solids[1].vertices + [wedge.geometry.solids[1].vertices[0]])
    ax.plot(verts[:, 0], verts[:, 1], "k-", lw=1.5)
    ax.set_title(f"still-water wedge, dp = {wedge.dp} m: body-fitted layers (red), fluid\n"
                 "packed against the slopes (cyan), tank floor (blue)")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"picture: {path}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="docs")
    args = ap.parse_args(argv)
    obstacle = preset_case("spheric_test2_dam_break_3d", resolution={"dp": 0.04, "h_over_dp": 2.0},
                           physics={"boundary": "mdbc"})
    p_obs = build_particles(obstacle)
    obstacle_figures(obstacle, p_obs)
    wedge = preset_case("still_water_wedge", resolution={"dp": 0.02})
    p_wedge = build_particles(wedge)
    draw(obstacle, p_obs, wedge, p_wedge, Path(args.out) / "body_fitted_layers.png")


if __name__ == "__main__":
    main()
