# 200 LAUVs in a grid formation on a straight line: 10 rows of 20 across the track, 15 m apart
# (d_COLAV = 10 m, so the slots keep 5 m more than COLAV needs). The slots and the start are
# generated (formation.pattern); the hand points start in their slots, the barycenter 10 m
# beside the path, so the whole fleet first converges onto it. No obstacles. Every node and the
# recorder run in one process (layout 'single', not 203 processes) and the bag holds the states
# (profile 'states': a recorder of every topic takes ~1000 messages a step and falls behind on
# 2 cores). Run it with `make mission SCENARIO=config/scenarios/fleet_200.yaml`; `--layout grouped`
# needs vehicles.controllers_per_process (50: 4 controller processes).
name: fleet_200
description: >-
  200 LAUVs, straight path, 10 x 20 grid formation 15 m apart, no obstacles, light current.
vehicles:
  count: 200
  model: ../vehicles/lauv_nominal.yaml
  actuation: moments
  hand_length_m: 1.0
initial:
  barycenter_ned: [0.0, 0.0, 20.0]
  # hand_offsets_ned left out: the slots turned to the heading (everyone starts in its slot)
  heading_deg: 0.0
  surge_mps: 1.0
environment:
  current_ned: [0.0, 0.1, 0.0]
path:
  type: straight
  start: [0.0, 10.0, 20.0]
  direction: [1.0, 0.0, 0.0]
formation:
  # rows across the track (y), one behind the other (x); sums to zero
  pattern: {type: grid, spacing_m: 15.0, columns: 20}
supervisor:
  rate_hz: 10.0
  d_colav_m: 10.0
  u_los_mps: 1.0
  lookahead_m: 15.0
  # A step of 200 vehicles takes ~0.3 s of wall time on 2 cores and a node may see its input
  # seconds late in a burst: the lockstep waits are long, so that none expires (a wait that expires
  # makes the mission depend on timing: metrics.json deterministic false); they cost nothing otherwise.
  lockstep_wait_s: 5.0
controller:
  mu_wait_s: 10.0
simulation:
  time_mode: lockstep
  physics_rate_hz: 100.0
  state_rate_hz: 10.0
  lockstep_timeout_s: 30.0
mission:
  duration_s: 30.0
  process_layout: single
  record_profile: states
