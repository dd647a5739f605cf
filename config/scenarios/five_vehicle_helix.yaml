# Five LAUVs in a 3D cross formation on a climbing helix (radius 60 m, ~3 deg slope),
# starting line abreast. Shows a larger fleet, a different path and COLAV while the
# vehicles sort themselves into their slots.
name: five_vehicle_helix
description: 5 LAUVs, helix path, 3D cross formation, no obstacles, moderate current.
vehicles:
  count: 5
  model: ../vehicles/lauv_nominal.yaml
  hand_length_m: 1.0
initial:
  barycenter_ned: [60.0, -10.0, 30.0]
  hand_offsets_ned: [[-30.0, 0.0, 0.0], [-15.0, 0.0, 0.0], [0.0, 0.0, 0.0], [15.0, 0.0, 0.0], [30.0, 0.0, 0.0]]
  heading_deg: 90.0
  surge_mps: 1.0
environment:
  current_ned: [0.1, -0.15, 0.0]
path:
  type: helix
  center: [0.0, 0.0, 30.0]
  radius: 60.0
  climb_per_rad: 3.0
formation:
  # along-track, cross-track, down in the path frame; sums to zero, every slot > d_COLAV apart
  offsets_path: [[10.0, 0.0, 0.0], [0.0, 12.0, 0.0], [0.0, -12.0, 0.0], [-10.0, 0.0, 6.0], [0.0, 0.0, -6.0]]
supervisor:
  d_colav_m: 10.0
  u_los_mps: 1.0
mission:
  duration_s: 400.0
