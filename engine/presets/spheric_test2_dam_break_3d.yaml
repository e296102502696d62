# SPHERIC benchmark test 2 (Kleefsman et al. 2005): 3D dam break on a box obstacle.
name: spheric_test2_dam_break_3d
description: >
  3D dam break with a box obstacle, SPHERIC benchmark test 2: tank 3.22 x 1 x 1 m (open roof), a
  water column x in [1.992, 3.22] m, full width, 0.55 m deep, released at t = 0, hitting the box
  x in [0.6635, 0.8245], y in [0.2955, 0.6985], 0.161 m high. Gauges H1-H4 (labelled as in the
  benchmark's data files) and pressure sensors P1-P8 on the box faces where the experiment has
  them (wall_pressure probes). The paper runs dp = 0.02 m with h/dp = 1.3 (about 170,000
  particles) for 6 s; reference spheric_test2.
dimension: 3
resolution:
  dp: 0.02
  h_over_dp: 1.3
geometry:
  fluid:
    - {type: box, name: water, min: [1.992, 0.0, 0.0], max: [3.22, 1.0, 0.55]}
  solids:
    - {type: tank, name: tank, min: [0.0, 0.0, 0.0], max: [3.22, 1.0, 1.0], open: [top]}
    - {type: box, name: obstacle, min: [0.6635, 0.2955, 0.0], max: [0.8245, 0.6985, 0.161]}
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
