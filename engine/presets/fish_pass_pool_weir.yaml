# The paper's pool-and-weir fish pass (English et al. 2022, Sect. 4.4, Table 1), weir only (gates closed), Q5 = 1.634 l/s.
#
# The paper gives the case in words, Table 1 and particle counts, not the drawing; the
# dimensions here are reconstructed from them:
# - slope 4.5 degrees (the paper), made by tilting gravity: the channel frame has x down the
#   bed, z normal to it, g = 9.81 (sin 4.5, 0, -cos 4.5); the baffles stand normal to the bed
#   (in the experiment they are vertical, 4.5 degrees from that);
# - pool length 0.66 m: the level falls about 52 mm from pool to pool in the weir-only cases
#   and the bed as much, 0.052 / tan 4.5 = 0.661 m;
# - weir crest 0.2 m above the bed, notch 0.08 m wide in the top corner: the weir equation
#   Q = 0.6 (2/3) sqrt(2 g) b h^1.5 at Q3 (2.267 l/s) and its 63 mm head over weir 3 gives
#   b = 0.081 m;
# - gate 0.07 x 0.07 m in the bottom corner: the orifice equation Q = 0.6 a sqrt(2 g dH) at Q2
#   (2.45 l/s) and its 31 mm steps gives a = 0.0052 m^2;
# - channel 0.25 m wide, walls and baffles 0.3 m high and 0.03 m thick (three layers at dp = 0.01 m,
#   h/dp = 1.3): with the 0.225 m pools of the weir-only case this makes 145,000 fluid and
#   229,000 particles in all at dp = 0.01 m, near the paper's 207,784 (its walls are thinner);
# - gates in the bottom corner at y = 0 and weirs in the top corner at y = 0.25 m in walls 1
#   and 3, the other way round in wall 2 (alternating, as the paper);
# - inlet 0.1 x 0.09 m in the bed at the centre of the upstream pool, outlet the same at the
#   centre of pool 3, both with the flow rate imposed (the paper's set-up: levels of Table 1
#   first, the flow rate kept at inlet and outlet);
# - initial levels: Table 1's, measured from the base of weir 3, in the channel frame at each
#   pool's centre; probes at the pool centres (bench/fish_pass.py turns them back into Table
#   1's levels, with the 0.3 s moving mean).
name: fish_pass_pool_weir
description: >
  The paper's 3D pool-and-weir fish pass, weir only (gates closed) at Q5 = 1.634 l/s:
  a channel on a 4.5 degree slope with three cross baffles making four pools, inflow in the
  bed of the upstream pool and outflow in the bed of pool 3, mDBC and Fick shifting. The
  dimensions are reconstructed from the paper's text and Table 1 (see the file's comments).
  A GPU-sized job: about 230,000 particles at dp = 0.01 m.
dimension: 3
resolution: {dp: 0.01, h_over_dp: 1.3}
gravity: [0.76968, 0.0, -9.77976]
fluid:
  sound_speed: {depth: 0.25}
geometry:
  fluid:
  - type: box
    name: inlet pool
    min: [0.0, 0.0, 0.0]
    max: [0.66, 0.25, 0.2246]
  - type: box
    name: pool 1
    min: [0.69, 0.0, 0.0]
    max: [1.32, 0.25, 0.2266]
  - type: box
    name: pool 2
    min: [1.35, 0.0, 0.0]
    max: [1.98, 0.25, 0.2264]
  - type: box
    name: pool 3
    min: [2.01, 0.0, 0.0]
    max: [2.64, 0.25, 0.2282]
  solids:
  - type: box
    name: side y0
    min: [-0.03, -0.03, -0.03]
    max: [2.67, 0.0, 0.3]
  - type: box
    name: side yW
    min: [-0.03, 0.25, -0.03]
    max: [2.67, 0.28, 0.3]
  - type: box
    name: upstream end
    min: [-0.03, 0.0, -0.03]
    max: [0.0, 0.25, 0.3]
  - type: box
    name: downstream end
    min: [2.64, 0.0, -0.03]
    max: [2.67, 0.25, 0.3]
  - type: box
    name: bed 0
    min: [0.0, 0.0, -0.03]
    max: [0.28, 0.25, 0.0]
  - type: box
    name: bed 1a
    min: [0.28, 0.0, -0.03]
    max: [0.38, 0.08, 0.0]
  - type: box
    name: bed 1b
    min: [0.28, 0.17, -0.03]
    max: [0.38, 0.25, 0.0]
  - type: box
    name: bed 2
    min: [0.38, 0.0, -0.03]
    max: [2.27, 0.25, 0.0]
  - type: box
    name: bed 3a
    min: [2.27, 0.0, -0.03]
    max: [2.37, 0.08, 0.0]
  - type: box
    name: bed 3b
    min: [2.27, 0.17, -0.03]
    max: [2.37, 0.25, 0.0]
  - type: box
    name: bed 4
    min: [2.37, 0.0, -0.03]
    max: [2.64, 0.25, 0.0]
  - type: box
    name: wall 1 below the crest
    min: [0.66, 0.0, 0.0]
    max: [0.69, 0.25, 0.2]
  - type: box
    name: wall 1 beside the weir
    min: [0.66, 0.0, 0.2]
    max: [0.69, 0.16999999999999998, 0.3]
  - type: box
    name: wall 2 below the crest
    min: [1.32, 0.0, 0.0]
    max: [1.35, 0.25, 0.2]
  - type: box
    name: wall 2 beside the weir
    min: [1.32, 0.08, 0.2]
    max: [1.35, 0.25, 0.3]
  - type: box
    name: wall 3 below the crest
    min: [1.98, 0.0, 0.0]
    max: [2.01, 0.25, 0.2]
  - type: box
    name: wall 3 beside the weir
    min: [1.98, 0.0, 0.2]
    max: [2.01, 0.16999999999999998, 0.3]
physics:
  boundary: mdbc
  shifting: {scheme: fick, coefficient: 2.0}
open_boundaries:
  zones:
  - name: inlet
    type: inlet
    points:
    - [0.28, 0.08, 0.0]
    - [0.38, 0.08, 0.0]
    - [0.28, 0.17, 0.0]
    normal: [0.0, 0.0, 1.0]
    flow_rate: 1.634
    flow_rate_units: l/s
  - name: outlet
    type: outlet
    points:
    - [2.27, 0.08, 0.0]
    - [2.37, 0.08, 0.0]
    - [2.27, 0.17, 0.0]
    normal: [0.0, 0.0, 1.0]
    flow_rate: 1.634
    flow_rate_units: l/s
time: {end: 30.0, output_interval: 0.5, probe_interval: 0.02}
probes:
- type: water_height
  name: inlet_pool
  position: [0.33, 0.125]
- type: water_height
  name: pool_1
  position: [1.005, 0.125]
- type: water_height
  name: pool_2
  position: [1.665, 0.125]
- type: water_height
  name: pool_3
  position: [2.325, 0.125]

