# Fly-by-Logic's reach-avoid on its map0 (yashpant/FlyByLogic, Maps_mrsl/map0.txt),
# original coordinates, 2 UAVs. `drake_codesign.mission.fbl_reach_avoid(n)` builds
# the same mission for 1..16 UAVs. Goal formula as Fly-by-Logic's:
# eventually[0,5] always[0,1] (in goal); separation is the inf-norm here (FbL
# used the 2-norm). With 0.5 m goal boxes, the best robustness is 0.25 m.
name: fbl-reach-avoid
description: Fly-by-Logic map0 reach-avoid, 2 UAVs.
drones:
  uav1: {start: [-1.25, -1.25, 1.75]}
  uav2: {start: [1.25, -1.25, 1.75]}
regions:
  goal:   {lower: [1.5, 1.5, 0.5], upper: [2.0, 2.0, 1.0]}
  unsafe: {lower: [-1.0, -1.0, 0.0], upper: [1.0, 1.0, 1.5]}
workspace: {lower: [-2.0, -2.0, 0.45], upper: [2.0, 2.0, 2.0]}
# Min-snap plans (jerk continuous, snap <= 40): the flat-rate certificates, whose model
# has the roll/pitch rates as states, need a bounded snap (issue 12).
limits: {velocity: 0.75, acceleration: 1.0, jerk: 5.0, snap: 40.0}
planner: {segment_duration: 1.0, sample_period: 0.05, smoothing: 50, spline: min-snap}
horizon: 6.0
spec: >
  eventually[0,5] always[0,1] (uav1 in goal) and always[0,6] not (uav1 in unsafe)
  and eventually[0,5] always[0,1] (uav2 in goal) and always[0,6] not (uav2 in unsafe)
  and always[0,6] dist(uav1, uav2) >= 0.2
