# paper_spiral_acoustic.yaml on a harsher link: a 6 s TDMA cycle (0.75 s per vehicle, 3.75 s for
# the topside's three 730-byte plans at 5 kbit/s), a quarter of the frames lost, plans of 12 s (two
# cycles), and coarser navigation (1 deg heading bias, fixes every 60 s). Where the method starts to
# fail: see README "Over an acoustic link" for what this mission measures.
name: paper_spiral_acoustic_harsh
description: >-
  Paper mission over a harsh acoustic link (TDMA cycle 6 s, 25 % loss) with DVL/INS navigation error.
vehicles:
  count: 3
  model: ../vehicles/lauv_nominal.yaml
  actuation: moments
  hand_length_m: 1.0
initial:
  barycenter_ned: [-5.0, -100.0, 18.0]
  hand_offsets_ned: [[0.0, -15.0, -7.0], [0.0, 15.0, -7.0], [0.0, 0.0, 14.0]]   # (73)
  heading_deg: 0.0
  surge_mps: 1.0
environment:
  current_ned: [0.0, 0.25, 0.05]                                             # (72)
  obstacles:
    - {id: cylinder, position_ned: [100.0, -10.0, 0.0], radius_m: 10.0, avoidance_radius_m: 20.0}
path:                                                                        # (69)-(70)
  type: spiral
  p0: [0.0, -40.0, 35.0]
  a: 40.0
  b: 20.0
  length: 100.0
formation:
  offsets_path: [[0.0, 10.0, 5.0], [0.0, -10.0, 5.0], [0.0, 0.0, -10.0]]     # (71)
supervisor:
  rate_hz: 10.0
  d_colav_m: 10.0
  u_los_mps: 1.0
  lookahead_m: 15.0
  k_xi: 0.5
  gains: {lambda_p1: 0.5, lambda_d1: 1.41, lambda_p2: 0.25, lambda_d2: 0.5, v2_max: 0.25,
          lambda_p3: 0.5, lambda_i3: 0.0625}
  obstacle_avoidance: {alpha_min_deg: 20.0, cone_profile: c1}
simulation:
  time_mode: lockstep
  physics_rate_hz: 100.0
  state_rate_hz: 10.0
mission:
  duration_s: 400.0
navigation:
  mode: dead_reckoning
  velocity_noise_mps: 0.01
  velocity_scale_error: 0.003
  heading_bias_rad: 0.0175          # 1 deg
  heading_noise_rad: 0.0017         # 0.1 deg
  depth_noise_m: 0.05
  attitude_noise_rad: 0.0017
  rate_noise_radps: 0.0005
  fix_period_s: 60.0
  fix_accuracy_m: 0.5
  fix_delay_s: 1.0
comms:
  mode: acoustic
  planner: predictive
  plan_horizon_s: 12.0              # two cycles
  tdma: {vehicle_slot_s: 0.75, topside_slot_s: 3.75}
  bit_rate_bps: 5000.0
  max_frame_bytes: 1024
  sound_speed_mps: 1500.0
  loss: {probability: 0.25, near_range_m: 1000.0, max_range_m: 3000.0}
  topside_position_ned: [0.0, 0.0, 0.0]
  fallback_after_s: 10.0
