# SPHERIC benchmark test 10 (Souto-Iglesias et al.): sloshing tank, low filling, water.
name: spheric_test10_sloshing
description: >
  2D sloshing tank of SPHERIC benchmark test 10 (the paper's Sect. 4.2): closed tank 0.9 m x
  0.508 m, water depth 0.093 m, rolling about the centre of its bottom with the measured roll
  angle (reference spheric_test10, shipped at 1 kHz). Sensor 1 sits on the left wall at the
  still-water level (a wall_pressure probe on the wall itself). The paper runs dp = 0.004 m and
  0.002 m with h/dp = 2.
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
    - type: tank
      name: tank
      min: [-0.45, 0.0]
      max: [0.45, 0.508]
      open: []
      motion:
        type: rotation
        axis_point: [0.0, 0.0]
        angle: {file: "refdata:spheric_test10/roll_motion_1khz.csv", column: roll_deg}
        angle_units: deg
physics:
  boundary: mdbc
time:
  end: 7.6
  output_interval: 0.05
  probe_interval: 0.001
probes:
  - {type: wall_pressure, name: sensor1, position: [-0.45, 0.093]}
  - {type: water_height, name: h_left, position: [-0.40]}
  - {type: kinetic_energy, name: kinetic_energy}
