# A dam break against a vertical cylinder: a curved obstacle that boxes cannot make, from a mesh.
name: dam_break_cylinder_3d
description: >
  3D dam break against a vertical circular cylinder read from an STL mesh (64 sides): tank 1.6 x
  0.6 x 0.6 m (open roof), a water column x in [0, 0.4] m, full width, 0.3 m deep, released at
  t = 0; cylinder radius 0.0625 m, 0.5 m tall, axis at x = 0.9 m, y = 0.3 m. Pressure on the
  cylinder's upstream line (wall_pressure probes at 0.02 and 0.06 m), water heights before,
  beside and behind it. dp = 0.02 m is a coarse run (about 40,000 particles) for a laptop; at
  dp = 0.005 m (about 2 million) it is a GPU job. Open the VTK output's boundary particles in
  ParaView and show "normal" as glyphs to check the mDBC normals on the curved wall.
dimension: 3
resolution:
  dp: 0.02
  h_over_dp: 1.3
geometry:
  fluid:
    - {type: box, name: water, min: [0.0, 0.0, 0.0], max: [0.4, 0.6, 0.3]}
  solids:
    - {type: tank, name: tank, min: [0.0, 0.0, 0.0], max: [1.6, 0.6, 0.6], open: [top]}
    - {type: mesh, name: cylinder, file: "refdata:meshes/cylinder_r0.0625_h0.5.stl", units: m}
physics:
  boundary: mdbc
time:
  end: 2.0
  output_interval: 0.05
  probe_interval: 0.005
probes:
  - {type: wall_pressure, name: C1, position: [0.8375, 0.3, 0.02]}
  - {type: wall_pressure, name: C2, position: [0.8375, 0.3, 0.06]}
  - {type: water_height, name: H_up, position: [0.7, 0.3]}
  - {type: water_height, name: H_side, position: [0.9, 0.15]}
  - {type: water_height, name: H_down, position: [1.1, 0.3]}
  - {type: kinetic_energy, name: kinetic_energy}
