# Error against run time: the still-water wedge (paper Sect. 4.1) with DBC and mDBC at three dp.
#   sph study bench/studies/still_water_wedge.yaml --out bench/results/still_water
# (about 12 minutes on two cores, one member at a time; --workers N runs N side by side, or
#  --service URL --token T runs the members as jobs on a service's workers.)
name: still water with a wedge, t = 4 s
description: >
  The still_water_wedge preset at dp = 0.04, 0.02 and 0.01 m with DBC and mDBC, to 4 s; each
  member's wall and fluid pressure against hydrostatics at the end time (engine.still_water).
base:
  preset: still_water_wedge
  overrides:
    time: {end: 4.0, output_interval: 1.0}
    output: {vtk: false}
sweep:
  mode: product
  fields:
    resolution.dp: [0.04, 0.02, 0.01]
    physics.boundary: [dbc, mdbc]
metric: {kind: still_water_wedge}
backend: cpu
