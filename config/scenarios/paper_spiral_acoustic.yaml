# The paper's mission (paper_spiral.yaml) at sea: each vehicle knows its state only from DVL-aided dead
# reckoning with occasional acoustic position fixes, and the supervisor is topside, talking to the
# vehicles over an acoustic modem link (nsb_topside_supervisor, acoustic_link). Figures and sources:
# - Navigation, as the vehicle's filtered INS solution gives it: a DVL scale error of 0.3 % (Doppler
#   velocity logs of this class are specified at +-0.3 % +-0.2 cm/s), 1 mm/s of white noise on the
#   filtered velocity, a heading from a low-cost AHRS with 0.5 deg bias and 0.1 deg noise, depth from a
#   pressure sensor with 1 cm noise (0.01 % of a 100 m range).
# - Absolute position fixes every 10 s, 0.1 m (1 sigma), used 1 s after they are measured and blended
#   in over 20 s (the navigation filter's smoothing): what a long-baseline (LBL) network gives at these
#   ranges. A USBL at 300 m (0.2-1 % of slant range) is 0.6-3 m; with 0.5 m fixes the final formation
#   error in the vehicles' own estimates is 0.12 m instead of 0.06 m (README, "At sea").
# - Modem: PSK at 5 kbit/s, frames up to 512 bytes (WHOI Micromodem-2 PSK rates run up to ~5 kbit/s
#   with packets of up to 2 kB; its 80 bit/s FSK frames hold 32 bytes: too small for a state report).
# - TDMA cycle 4 s: one 0.5 s slot per vehicle (a 37-byte report takes 0.06 s, plus up to 0.3 s of
#   propagation at 450 m) and 2.5 s for the topside's three 490-byte plans (2.35 s at 5 kbit/s).
# - 10 % of frames lost up to 1 km from the topside modem, rising to all beyond 3 km.
# Run it with `make mission SCENARIO=config/scenarios/paper_spiral_acoustic.yaml`.
name: paper_spiral_acoustic
description: >-
  Paper section III-F mission with DVL/INS navigation error and the supervisor topside over an
  acoustic link (TDMA cycle 4 s, 5 kbit/s, 10 % loss).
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
  velocity_noise_mps: 0.001         # the INS-filtered velocity (a raw DVL sample: ~1 cm/s)
  velocity_scale_error: 0.003
  heading_bias_rad: 0.0087          # 0.5 deg
  heading_noise_rad: 0.0017         # 0.1 deg
  depth_noise_m: 0.01
  attitude_noise_rad: 0.0017
  rate_noise_radps: 0.0005
  fix_period_s: 10.0
  fix_accuracy_m: 0.1
  fix_delay_s: 1.0
  fix_blend_s: 20.0
comms:
  mode: acoustic
  planner: predictive
  plan_horizon_s: 8.0               # two cycles: a lost plan is survived
  tdma: {vehicle_slot_s: 0.5, topside_slot_s: 2.5}
  bit_rate_bps: 5000.0
  max_frame_bytes: 512
  sound_speed_mps: 1500.0
  loss: {probability: 0.1, near_range_m: 1000.0, max_range_m: 3000.0}
  topside_position_ned: [0.0, 0.0, 0.0]
  fallback_after_s: 10.0
