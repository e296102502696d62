"""Particles from the case geometry: lattice fill, wall layers, wetted surfaces and mDBC ghosts.

- All particles sit on one lattice ``origin + (i + 1/2) dp``, aligned with the first tank's
  interior so that its walls lie half a spacing beyond the first fluid layer. Sharing one lattice
  leaves no void between fluid and walls (a void next to a wall is missing water: it fills while
  the run goes on and sets the still water moving) and keeps every pair at least ``dp`` apart.
- Boundary particles are the lattice points of a solid (closed) within ``ceil(2h/dp)`` spacings of
  its wetted surface, so the walls cover the kernel support. Fluid particles are the lattice
  points of the fluid regions that no solid covers.
- The *wetted surface* (the boundary interface of the paper) is the part of the solids' surfaces
  that faces fluid: tank interior faces, box faces and polygon edges, minus the parts covered by
  another solid. For mDBC every boundary particle gets the closest point ``p`` of that surface; its
  ghost node is ``2p - r_b`` (a mirror across a flat wall, through the corner point in the outer
  block of a concave corner, Fig. 1c). Where two or three facets are equally close (the bisector
  of a convex edge or tip) the point is their common corner, as in DualSPHysics.

Modules: :mod:`~engine.geometry.regions` (what a solid covers), :mod:`~engine.geometry.facets`
(the wetted surface), :mod:`~engine.geometry.normals` (interface points), :mod:`~engine.geometry.
lattice` (the fill), :mod:`~engine.geometry.density` (initial density),
:mod:`~engine.geometry.particles` (counting and building the particle set).
"""

from engine.geometry.density import BOUNDARY, FLUID, initial_density
from engine.geometry.facets import Facets, surface_distance, wetted_facets
from engine.geometry.lattice import lattice_origin
from engine.geometry.normals import interface_points, mdbc_normals
from engine.geometry.particles import ParticleSet, build_particles, count_particles
from engine.geometry.regions import shape_polygon_2d

__all__ = ["BOUNDARY", "FLUID", "initial_density", "Facets", "surface_distance",
           "wetted_facets", "lattice_origin", "interface_points", "mdbc_normals", "ParticleSet",
           "build_particles", "count_particles", "shape_polygon_2d"]
