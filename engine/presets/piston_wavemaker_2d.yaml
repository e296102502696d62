# Piston wave maker: a flume 0.3 m deep, a piston at its left end, a 1:4 beach at its right end.
name: piston_wavemaker_2d
description: >
  2D flume with water 0.3 m deep: a vertical piston at x = 0 moves sinusoidally (period 1 s,
  amplitude 15 mm, so stroke S = 30 mm), growing over its first 2 s; the waves run 5 m to a 1:4
  beach. Water-height gauges at one, one and a half and two wavelengths (1.37 m at kd = 1.37)
  from the piston. Linear wave-maker theory gives H/S = 2 (cosh 2kd - 1) / (sinh 2kd + 2kd).
dimension: 2
resolution:
  dp: 0.01
  h_over_dp: 2.0
domain:
  min: [-0.3, -0.1]
  max: [6.7, 0.8]
geometry:
  fluid:
    - {type: box, name: water, min: [0.0, 0.0], max: [6.5, 0.3]}
  solids:
    - {type: tank, name: flume, min: [-0.2, 0.0], max: [6.5, 0.6], open: [left, top]}
    - {type: polygon, name: beach, vertices: [[5.0, 0.0], [6.5, 0.0], [6.5, 0.375]]}
    - type: box
      name: piston
      min: [-0.04, 0.0]
      max: [0.0, 0.6]
      motion:
        type: translation
        direction: [1.0, 0.0]
        sinusoid: {amplitude: 0.015, period: 1.0}
        ramp: 2.0
physics:
  boundary: mdbc
time:
  end: 10.0
  output_interval: 0.5
  probe_interval: 0.01
probes:
  - {type: water_height, name: g1, position: [1.373]}
  - {type: water_height, name: g15, position: [2.06]}
  - {type: water_height, name: g2, position: [2.746]}
  - {type: kinetic_energy, name: kinetic_energy}
