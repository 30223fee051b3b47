name: stlpy-multitarget
description: >
  Visit one target of each of five groups, avoid the obstacle (stlpy's
  random_multitarget with 1 obstacle, 5 groups of 2, seed 0).
  Translated from stlpy's benchmark of the same name (2D double integrator, unit time
  step, |v| <= 1, |u| <= 0.5, workspace [0, 10]^2): the plane is z = 1 (a flat
  workspace), regions span z 0..2 so that their robustness is the 2D one.
  Segments of 3 s: a min-jerk segment (zero acceleration at its waypoints)
  changes the velocity by at most 1.875 dp_max / T, 0.25 m/s per s with 1 s
  segments (not satisfied: best found -0.047 m at 1 s, -0.071 m at 0.05 s),
  0.49 m/s per s with 3 s ones (stlpy's |u| <= 0.5), which satisfy it at both
  sample periods.
drones:
  robot: {start: [5, 2, 1]}
regions:
  obstacle: {lower: [4.939, 6.437, 0], upper: [6.939, 8.437, 2]}
  target1a: {lower: [5.425, 4.904, 0], upper: [6.425, 5.904, 2]}
  target1b: {lower: [3.813, 5.813, 0], upper: [4.813, 6.813, 2]}
  target2a: {lower: [3.938, 8.026, 0], upper: [4.938, 9.026, 2]}
  target2b: {lower: [8.673, 3.451, 0], upper: [9.673, 4.451, 2]}
  target3a: {lower: [7.126, 4.76, 0], upper: [8.126, 5.76, 2]}
  target3b: {lower: [5.112, 8.33, 0], upper: [6.112, 9.33, 2]}
  target4a: {lower: [0.639, 0.784, 0], upper: [1.639, 1.784, 2]}
  target4b: {lower: [0.182, 7.494, 0], upper: [1.182, 8.494, 2]}
  target5a: {lower: [7.003, 7.83, 0], upper: [8.003, 8.83, 2]}
  target5b: {lower: [8.808, 7.192, 0], upper: [9.808, 8.192, 2]}
workspace: {lower: [0, 0, 1], upper: [10, 10, 1]}
limits: {velocity: 1.0, acceleration: 0.5, jerk: 2.0}
planner: {segment_duration: 3.0, sample_period: 0.05, smoothing: 10}
horizon: 15
spec: >
  always[0,15] not (robot in obstacle)
  and eventually[0,15] (robot in target1a or robot in target1b)
  and eventually[0,15] (robot in target2a or robot in target2b)
  and eventually[0,15] (robot in target3a or robot in target3b)
  and eventually[0,15] (robot in target4a or robot in target4b)
  and eventually[0,15] (robot in target5a or robot in target5b)
