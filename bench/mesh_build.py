"""Case build time from a large mesh: particles and mDBC normals for a 3D case whose obstacle is a
sphere of about 100,000 triangles, with the share of the time spent in the mesh's inside test
(fast winding number) and its closest-point search (AABB tree).

    python bench/mesh_build.py [--triangles 100000] [--particles 1000000]

The tank is a 1 m cube with water 0.6 m deep around a sphere of radius 0.25 m resting 0.05 m
above the floor; dp is chosen for the requested particle count. Prints wall time, the two
shares, peak memory (ru_maxrss) and the counts.
"""

from __future__ import annotations

import argparse
import base64
import math
import os
import resource
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import trimesh  # noqa: E402

from engine.case import case_from_dict  # noqa: E402
from engine.geometry import build_particles  # noqa: E402
from engine.geometry import meshes  # noqa: E402


def sphere(triangles: int) -> trimesh.Trimesh:
    n = max(8, math.ceil(math.sqrt(triangles / 4)))      # a uv sphere has 4 n (n - 1) faces
    return trimesh.creation.uv_sphere(radius=0.25, count=[n, n])


def case(mesh: trimesh.Trimesh, particles: int):
    # the tank and the water make nearly all particles: 0.535 m^3 of fluid beside the sphere
    # and 5 m^2 of walls in 3 layers; 1 / dp whole, so that the tank's walls lie on the fluid's
    # lattice (as they do in a real case)
    n = next(n for n in range(4, 10_000) if 0.535 * n ** 3 + 15 * n ** 2 >= particles)
    dp = 1.0 / n
    mesh.apply_translation([0.5, 0.5, 0.3])
    data = base64.b64encode(mesh.export(file_type="stl")).decode()
    return case_from_dict({
        "name": "mesh_build", "dimension": 3, "resolution": {"dp": dp, "h_over_dp": 1.3},
        "geometry": {"fluid": [{"type": "box", "min": [0, 0, 0], "max": [1, 1, 0.6]}],
                     "solids": [{"type": "tank", "min": [0, 0, 0], "max": [1, 1, 1]},
                                {"type": "mesh", "name": "sphere", "data": data,
                                 "format": "stl", "units": "m"}]},
        "physics": {"boundary": "mdbc"},
        "time": {"end": 1.0, "output_interval": 0.1, "probe_interval": 0.01}})


def timed(method, spent, key):
    def wrapper(self, points, *args):
        t = time.perf_counter()
        try:
            return method(self, points, *args)
        finally:
            spent[key] += time.perf_counter() - t
    return wrapper


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--triangles", type=int, default=100_000)
    ap.add_argument("--particles", type=int, default=1_000_000)
    args = ap.parse_args()
    mesh = sphere(args.triangles)
    t0 = time.perf_counter()
    c = case(mesh, args.particles)           # reading and checking the mesh happen here
    t_case = time.perf_counter() - t0
    spent = {"inside": 0.0, "closest": 0.0}
    meshes.SolidMesh.winding = timed(meshes.SolidMesh.winding, spent, "inside")
    meshes.SolidMesh.closest = timed(meshes.SolidMesh.closest, spent, "closest")
    t0 = time.perf_counter()
    p = build_particles(c)
    t_build = time.perf_counter() - t0
    total = t_case + t_build
    print(f"mesh: {len(mesh.faces):,} triangles; dp = {c.dp:.5f} m")
    print(f"particles: {p.counts['total']:,} ({p.counts['fluid']:,} fluid, "
          f"{p.counts['boundary']:,} boundary, {p.counts['solids'][1]:,} on the mesh)")
    print(f"wall time: {total:.1f} s (case load and mesh checks {t_case:.1f} s, particles "
          f"{t_build:.1f} s)")
    print(f"  inside test (winding number): {spent['inside']:.1f} s "
          f"({100 * spent['inside'] / total:.0f} %)")
    print(f"  closest-point search (AABB): {spent['closest']:.1f} s "
          f"({100 * spent['closest'] / total:.0f} %)")
    print(f"peak memory: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GiB")


if __name__ == "__main__":
    main()
