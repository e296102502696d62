# SPHERIC benchmark test 10 (Souto-Iglesias et al.): sloshing tank, low filling, water.
name: spheric_test10_sloshing
description: >
  2D sloshing tank of SPHERIC benchmark test 10: closed tank 0.9 m x 0.508 m, water depth
  0.093 m, sensor 1 on the left wall at the still-water level (a wall_pressure probe on the
  wall itself). The tank is at rest here; its roll motion (reference spheric_test10)
  arrives with moving boundaries.
dimension: 2
resolution:
  dp: 0.004
  h_over_dp: 2.0
fluid:
  rho0: 998.0
geometry:
  fluid:
    - {type: box, name: water, min: [-0.45, 0.0], max: [0.45, 0.093]}
  solids:
    - {type: tank, name: tank, min: [-0.45, 0.0], max: [0.45, 0.508], open: []}
physics:
  boundary: mdbc
time:
  end: 8.0
  output_interval: 0.05
  probe_interval: 0.001
probes:
  - {type: wall_pressure, name: sensor1, position: [-0.45, 0.093]}
  - {type: water_height, name: h_left, position: [-0.40]}
  - {type: kinetic_energy, name: kinetic_energy}
