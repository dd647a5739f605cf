# The paper's mission over the acoustic link, degraded: the TDMA cycle from 0.1 to 8 s (3 vehicle slots
# of 0.125 cycle each, then the topside's of 0.625 cycle; plans of 2 cycles + one step, so one lost plan
# is survived) x frame loss 0-30 % x the predictive planner or the naive baseline (stale reports, one
# NSB update per cycle, its mu held): 7 x 4 x 2 = 56 runs. The supervisor and the controllers are the
# ideal-navigation ones (no navigation error), so what degrades is the link alone.
#   make campaign CAMPAIGN=config/campaigns/acoustic_degradation.yaml CAMPAIGN_ARGS="--engine core"
# The bit rate is fixed high enough that every frame fits every slot down to the 0.1 s cycle (a 37-byte
# report in a 12.5 ms slot needs 23.7 kbit/s): below a cycle of ~2 s this is not an acoustic figure
# (a 5 kbit/s PSK modem fits the frames from a 2 s cycle up); it isolates the cycle's delay and
# update rate from the frame time, which at this rate is at most 0.25 s (a 976-byte plan).
name: acoustic_degradation
description: >-
  Paper section III-F mission over the acoustic link: TDMA cycle 0.1-8 s x frame loss 0-30 % x
  predictive planner / naive baseline.
base: ../scenarios/paper_spiral.yaml
set:
  comms.mode: acoustic
  comms.bit_rate_bps: 32000.0
  comms.max_frame_bytes: 1024              # a plan of 16.1 s (161 steps) is 976 bytes
grid:
  cycle_s: [0.1, 0.5, 1, 2, 4, 6, 8]       # not a scenario field: the TDMA cycle the slots derive from
  comms.loss.probability: [0.0, 0.1, 0.2, 0.3]
  comms.planner: [predictive, naive]
derive:
  comms.tdma.vehicle_slot_s: {scale: [cycle_s, 0.125, 0.0]}
  comms.tdma.topside_slot_s: {scale: [cycle_s, 0.625, 0.0]}
  comms.plan_horizon_s: {scale: [cycle_s, 2.0, 0.1]}
success:
  min_inter_vehicle_distance_m: '>= 9.5'   # d_COLAV = 10 m, 0.5 m of overshoot allowed
  min_obstacle_clearance_m: '>= 10'        # from the obstacle's surface
  formation_error_final_m: '<= 0.1'
  path_error_final_m: '<= 0.1'
metrics: [min_inter_vehicle_distance_m, min_obstacle_clearance_m, formation_error_final_m, path_error_final_m]
run_figures: false
