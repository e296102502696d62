# Sharp-crested weir: a pool fed from below, a plate weir, the nappe falling into a drain.
name: weir_2d
description: >
  2D sharp-crested weir (Rehbock): a pool 0.8 m long, fed upwards through an inlet in its bed
  (0.2 m wide, at the upstream end), spills over a plate 0.2 m high (P) and four particle
  layers thick; the nappe falls onto a drain, an outlet in the floor downstream. The discharge,
  60.8 l/s per metre, gives a head of 0.1 m by the Rehbock weir equation
  Q = Cd (2/3) sqrt(2 g) h^1.5 with Cd = 0.611 + 0.08 h / P. The gauge 'pool' stands 0.45 m
  (4.5 heads) upstream of the plate, where the head is measured.
dimension: 2
resolution:
  dp: 0.01
  h_over_dp: 2.0
fluid:
  sound_speed: {depth: 0.3}
geometry:
  fluid:
    - {type: box, name: pool, min: [0.0, 0.0], max: [0.8, 0.29]}
  solids:
    - {type: box, name: upstream wall, min: [-0.04, -0.04], max: [0.0, 0.6]}
    - {type: box, name: bed, min: [0.2, -0.04], max: [0.84, 0.0]}
    - {type: box, name: plate, min: [0.8, 0.0], max: [0.84, 0.2]}
    - {type: box, name: downstream wall, min: [1.2, -0.04], max: [1.24, 0.6]}
physics:
  boundary: dbc
open_boundaries:
  zones:
    - {name: inlet, type: inlet, points: [[0.0, 0.0], [0.2, 0.0]], normal: [0.0, 1.0],
       flow_rate: 60.8, flow_rate_units: l/s}
    - {name: drain, type: outlet, points: [[0.84, 0.0], [1.2, 0.0]], normal: [0.0, 1.0]}
time:
  end: 4.0
  output_interval: 0.25
  probe_interval: 0.01
probes:
  - {type: water_height, name: pool, position: [0.35]}
