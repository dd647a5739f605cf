# The paper's triangle formation on a straight line, crossed by an obstacle moving at
# 0.4 m/s (a constant-velocity track, e.g. a drifting vessel) that reaches the path just as
# the fleet arrives. Collision cones with the obstacle's velocity, eq. (42).
name: moving_obstacle
description: 3 LAUVs on a straight line; a cylinder crosses the path at 0.4 m/s.
vehicles:
  count: 3
  model: ../vehicles/lauv_nominal.yaml
initial:
  barycenter_ned: [-10.0, 5.0, 20.0]
  hand_offsets_ned: [[0.0, 10.0, 5.0], [0.0, -10.0, 5.0], [0.0, 0.0, -10.0]]
environment:
  current_ned: [0.0, 0.2, 0.0]
  obstacles:
    - {id: drifter, position_ned: [200.0, -80.0, 0.0], velocity_ned: [0.0, 0.4, 0.0],
       radius_m: 8.0, avoidance_radius_m: 20.0}
path:
  type: straight
  start: [0.0, 0.0, 20.0]
  direction: [1.0, 0.0, 0.0]
formation:
  offsets_path: [[0.0, 10.0, 5.0], [0.0, -10.0, 5.0], [0.0, 0.0, -10.0]]
mission:
  duration_s: 350.0
