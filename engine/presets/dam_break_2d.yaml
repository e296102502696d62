# Collapse of a water column on a dry bed: Martin & Moyce (1952), square column a = 2.25 in.
name: dam_break_2d
description: >
  2D dam break of Martin & Moyce (1952) geometry: a water column a = 0.05715 m wide and 2a high
  against the back wall (x = 0) of a tank 10a long, released at t = 0. The surge front along the
  bed (probe "front") is compared with the measured front positions (reference
  martin_moyce_1952, in Z = x/a and T = t sqrt(2g/a)).
dimension: 2
resolution:
  dp: 0.0011430
  h_over_dp: 2.0
geometry:
  fluid:
    - {type: box, name: column, min: [0.0, 0.0], max: [0.05715, 0.1143]}
  solids:
    - {type: tank, name: tank, min: [0.0, 0.0], max: [0.5715, 0.2286], open: [top]}
physics:
  boundary: mdbc
time:
  end: 0.3
  output_interval: 0.005
  probe_interval: 0.002
probes:
  - {type: water_height, name: h_column, position: [0.01]}
  - {type: wall_pressure, name: p_back_wall, position: [0.0, 0.01]}
  - {type: kinetic_energy, name: kinetic_energy}
  - {type: surge_front, name: front, axis: x}
