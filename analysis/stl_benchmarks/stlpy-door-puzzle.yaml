name: stlpy-door-puzzle
description: >
  Pick up key1 before passing door1 and key2 before door2, then reach the
  goal (stlpy's door puzzle with 2 key-door pairs).
  Translated from stlpy's benchmark of the same name (2D double integrator, unit time
  step, |v| <= 1, |u| <= 0.5, workspace [0, 10]^2): the plane is z = 1 (a flat
  workspace), regions span z 0..2 so that their robustness is the 2D one.
  Segments of 1.5 s: a min-jerk segment (zero acceleration at its waypoints)
  changes the velocity by at most 1.875 dp_max / T, 0.25 m/s per s with 1 s
  segments (not satisfied: best found -0.095 m at 0.05 s), 0.375 with 1.5 s.
  1.5 s is no whole number of 1 s samples: stlpy-door-puzzle-1s.yaml is the
  1 s variant.
drones:
  robot: {start: [6, 1, 1]}
regions:
  goal: {lower: [14.1, 4.1, 0], upper: [14.9, 5.9, 2]}
  wall1: {lower: [8, -0.01, 0], upper: [15.01, 4, 2]}
  wall2: {lower: [8, 6, 0], upper: [15.01, 10.01, 2]}
  wall3: {lower: [3.5, -0.01, 0], upper: [5, 2.5, 2]}
  wall4: {lower: [-0.01, 4, 0], upper: [2.5, 6, 2]}
  wall5: {lower: [3.5, 7.5, 0], upper: [5, 10.01, 2]}
  door1: {lower: [12.8, 3.99, 0], upper: [14, 6.01, 2]}
  door2: {lower: [11.5, 3.99, 0], upper: [12.7, 6.01, 2]}
  key1: {lower: [1, 1, 0], upper: [2, 2, 2]}
  key2: {lower: [1, 8, 0], upper: [2, 9, 2]}
workspace: {lower: [0, 0, 1], upper: [15, 10, 1]}
limits: {velocity: 1.0, acceleration: 0.5, jerk: 2.0}
planner: {segment_duration: 1.5, sample_period: 0.05, smoothing: 10}
horizon: 30
spec: >
  always[0,30] (not (robot in wall1) and not (robot in wall2) and not (robot in wall3) and not (robot in wall4) and not (robot in wall5))
  and (not (robot in door1) until[0,30] (robot in key1))
  and (not (robot in door2) until[0,30] (robot in key2))
  and eventually[0,30] (robot in goal)
