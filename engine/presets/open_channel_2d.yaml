# Uniform flow in an open channel: an inlet imposes the velocity, an outlet the level.
name: open_channel_2d
description: >
  2D channel 1 m long with water 0.1 m deep on a frictionless-looking bed (artificial viscosity
  only). The inlet at x = 0 pushes 0.1 m/s along x (0.01 m^3/s per metre of width, 10 l/s/m);
  the outlet at x = 1 m holds the level at 0.1 m with a hydrostatic buffer. After the start-up
  surge has run out (a few channel lengths at sqrt(g h) = 1 m/s), the outflow equals the inflow
  and the water level is flat. Gauges at a quarter, half and three quarters of the length.
dimension: 2
resolution:
  dp: 0.01
  h_over_dp: 2.0
geometry:
  fluid:
    - {type: box, name: water, min: [0.0, 0.0], max: [1.0, 0.1]}
  solids:
    # The bed runs on under both buffers (4 layers of dp = 0.04 m) and a little beyond.
    - {type: box, name: bed, min: [-0.1, -0.04], max: [1.1, 0.0]}
physics:
  boundary: dbc
open_boundaries:
  zones:
    - {name: inlet, type: inlet, points: [[0.0, 0.0], [0.0, 0.1]], normal: [1.0, 0.0],
       velocity: 0.1}
    - {name: outlet, type: outlet, points: [[1.0, 0.0], [1.0, 0.1]], normal: [-1.0, 0.0],
       level: 0.1}
time:
  end: 6.0
  output_interval: 0.25
  probe_interval: 0.02
probes:
  - {type: water_height, name: h25, position: [0.25]}
  - {type: water_height, name: h50, position: [0.5]}
  - {type: water_height, name: h75, position: [0.75]}
