# SPHERIC benchmark test 2 (Kleefsman et al. 2005): 3D dam break on a box obstacle.
name: spheric_test2_dam_break_3d_stl
description: >
  SPHERIC benchmark test 2 with its obstacle read from an STL file in millimetres, as CAD gives
  it: the same case as spheric_test2_dam_break_3d, whose particles, normals and ghosts it
  reproduces exactly (the mesh's faces are axis-aligned rectangles). A template for cases built
  from meshes: replace the file and its units; reference spheric_test2.
dimension: 3
resolution:
  dp: 0.02
  h_over_dp: 1.3
geometry:
  fluid:
    - {type: box, name: water, min: [1.992, 0.0, 0.0], max: [3.22, 1.0, 0.55]}
  solids:
    - {type: tank, name: tank, min: [0.0, 0.0, 0.0], max: [3.22, 1.0, 1.0], open: [top]}
    - {type: mesh, name: obstacle, file: "refdata:meshes/spheric2_obstacle_mm.stl", units: mm}
physics:
  boundary: mdbc
time:
  end: 6.0
  output_interval: 0.05
  probe_interval: 0.005
probes:
  - {type: water_height, name: H1, position: [1.488, 0.5]}
  - {type: water_height, name: H2, position: [0.992, 0.5]}
  - {type: water_height, name: H3, position: [0.496, 0.5]}
  - {type: water_height, name: H4, position: [2.638, 0.5]}
  - {type: wall_pressure, name: P1, position: [0.8245, 0.471, 0.021]}
  - {type: wall_pressure, name: P2, position: [0.8245, 0.471, 0.061]}
  - {type: wall_pressure, name: P3, position: [0.8245, 0.471, 0.101]}
  - {type: wall_pressure, name: P4, position: [0.8245, 0.471, 0.141]}
  - {type: wall_pressure, name: P5, position: [0.8035, 0.471, 0.161]}
  - {type: wall_pressure, name: P6, position: [0.7635, 0.471, 0.161]}
  - {type: wall_pressure, name: P7, position: [0.7235, 0.471, 0.161]}
  - {type: wall_pressure, name: P8, position: [0.6835, 0.471, 0.161]}
  - {type: kinetic_energy, name: kinetic_energy}
