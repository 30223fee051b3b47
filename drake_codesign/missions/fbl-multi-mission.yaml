# Fly-by-Logic's multi-mission on its map1 (yashpant/FlyByLogic,
# CaseStudy/CaseStudyMain_iccps.m and case_robustness.m), original coordinates,
# 4 UAVs. `drake_codesign.mission.fbl_multi_mission(n)` builds it for 2..4 UAVs.
# As in Fly-by-Logic's code, odd UAVs deliver (deliver in [0,10], base in
# [10,20]) and even UAVs patrol (zone1, zone2, zone1, zone2 in consecutive 5 s
# windows); all avoid unsafe1/unsafe2 and keep 0.1 m separation (inf-norm here,
# FbL used the 2-norm). Goal boxes are 1 m cubes: the best robustness is 0.5 m.
name: fbl-multi-mission
description: Fly-by-Logic map1 multi-mission, 4 UAVs.
drones:
  uav1: {start: [-4.0, -4.0, 3.0]}
  uav2: {start: [-4.0, 4.0, 2.0]}
  uav3: {start: [1.25, 0.0, 4.0]}
  uav4: {start: [-1.25, 0.0, 4.0]}
regions:
  deliver: {lower: [3.5, 3.5, 1.5], upper: [4.5, 4.5, 2.5]}
  zone1:   {lower: [-0.5, -0.5, 3.5], upper: [0.5, 0.5, 4.5]}
  zone2:   {lower: [3.5, -4.5, 1.5], upper: [4.5, -3.5, 2.5]}
  base:    {lower: [-4.5, 3.5, 0.5], upper: [-3.5, 4.5, 1.5]}
  unsafe1: {lower: [-2.0, -2.0, 0.0], upper: [-1.0, -1.0, 2.5]}
  unsafe2: {lower: [1.0, 1.0, 0.0], upper: [2.0, 2.0, 4.0]}
workspace: {lower: [-5.0, -5.0, 0.0], upper: [5.0, 5.0, 5.0]}
# Fly-by-Logic's map1 limits (v 1, a 2) with jerk 10. (Until the mixer gave yaw the
# lowest priority, the rate steps of the min-jerk plan's jerk jumps flipped uav2 near
# t = 18 s at jerk 10, and the mission planned with jerk 5: robustness 0.219, not 0.344.)
# Min-snap plans with jerk 5 and snap 40 (issue 12): the flat-rate certificates (roll and
# pitch rates as states, torques the rotors can give) cover these limits; at jerk 10
# the rotors leave no torque for the feedback (analysis/search_flat_rate.py).
# Jerk 3.5, not 5: the 100 Hz hold is proven at map1 only up to jerk 3.5
# (flat-rate-map1-calm-100hz), and it costs nothing: with 1 s min-snap segments the
# snap limit binds first (|dp| <= 40 / 140 m per segment, jerk <= 11.96 |dp| = 3.42),
# so the plan and its robustness (0.322 m) are those of jerk 5.
limits: {velocity: 1.0, acceleration: 2.0, jerk: 3.5, snap: 40.0}
planner: {segment_duration: 1.0, sample_period: 0.05, smoothing: 10, spline: min-snap}
horizon: 20.0
spec: >
  eventually[0,10] (uav1 in deliver) and eventually[10,20] (uav1 in base)
  and always[0,20] not (uav1 in unsafe1) and always[0,20] not (uav1 in unsafe2)
  and eventually[0,5] (uav2 in zone1) and eventually[5,10] (uav2 in zone2)
  and eventually[10,15] (uav2 in zone1) and eventually[15,20] (uav2 in zone2)
  and always[0,20] not (uav2 in unsafe1) and always[0,20] not (uav2 in unsafe2)
  and eventually[0,10] (uav3 in deliver) and eventually[10,20] (uav3 in base)
  and always[0,20] not (uav3 in unsafe1) and always[0,20] not (uav3 in unsafe2)
  and eventually[0,5] (uav4 in zone1) and eventually[5,10] (uav4 in zone2)
  and eventually[10,15] (uav4 in zone1) and eventually[15,20] (uav4 in zone2)
  and always[0,20] not (uav4 in unsafe1) and always[0,20] not (uav4 in unsafe2)
  and always[0,20] dist(uav1, uav2) >= 0.1 and always[0,20] dist(uav1, uav3) >= 0.1
  and always[0,20] dist(uav1, uav4) >= 0.1 and always[0,20] dist(uav2, uav3) >= 0.1
  and always[0,20] dist(uav2, uav4) >= 0.1 and always[0,20] dist(uav3, uav4) >= 0.1
