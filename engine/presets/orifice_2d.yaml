# Submerged orifice: a gate with an opening under it between two pools; a weir at the end of
# the second pool sets its level (the tailwater), as in a laboratory flume.
name: orifice_2d
description: >
  2D submerged orifice: a pool 0.5 m long, fed upwards through an inlet in its bed (0.2 m wide,
  at the upstream end), empties through a 0.08 m opening under a gate four particle layers
  thick into a second pool 0.8 m long. A plate weir 0.2 m high (as weir_2d's) closes the second
  pool and holds its level at the weir's head above the crest; the overflow falls onto a drain
  in the floor beyond. The discharge, 73.6 l/s per metre, gives a head difference of 0.12 m
  across the gate by the orifice equation Q = Cd a sqrt(2 g dH) with Cd = 0.6, and a head of
  0.113 m over the weir by Rehbock's equation. Gauges 'upstream' and 'downstream' stand 0.3 m
  either side of the gate.
dimension: 2
resolution:
  dp: 0.01
  h_over_dp: 2.0
fluid:
  sound_speed: {depth: 0.44}
geometry:
  fluid:
    - {type: box, name: upstream pool, min: [0.0, 0.0], max: [0.5, 0.43]}
    - {type: box, name: under the gate, min: [0.5, 0.0], max: [0.54, 0.08]}
    - {type: box, name: downstream pool, min: [0.54, 0.0], max: [1.34, 0.31]}
  solids:
    - {type: box, name: upstream wall, min: [-0.04, -0.04], max: [0.0, 0.7]}
    - {type: box, name: bed, min: [0.2, -0.04], max: [1.38, 0.0]}
    - {type: box, name: gate, min: [0.5, 0.08], max: [0.54, 0.7]}
    - {type: box, name: tailwater weir, min: [1.34, 0.0], max: [1.38, 0.2]}
    - {type: box, name: end wall, min: [1.74, -0.04], max: [1.78, 0.6]}
physics:
  boundary: dbc
open_boundaries:
  zones:
    - {name: inlet, type: inlet, points: [[0.0, 0.0], [0.2, 0.0]], normal: [0.0, 1.0],
       flow_rate: 73.6, flow_rate_units: l/s}
    - {name: drain, type: outlet, points: [[1.38, 0.0], [1.74, 0.0]], normal: [0.0, 1.0]}
time:
  end: 4.0
  output_interval: 0.25
  probe_interval: 0.01
probes:
  - {type: water_height, name: upstream, position: [0.2]}
  - {type: water_height, name: downstream, position: [0.84]}
