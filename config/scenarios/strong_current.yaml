# The paper's mission in a current more than twice as strong, with a head component:
# V_c = [-0.25, 0.5, 0.05] m/s (0.56 m/s). The supervisor never knows the current; the
# hand-position controllers cancel it through the water-relative velocity, and the LOS
# integral state p_v, eq. (33), removes what is left.
name: strong_current
description: Paper mission (spiral, triangle, cylinder) in a 0.56 m/s current.
vehicles:
  count: 3
  model: ../vehicles/lauv_nominal.yaml
initial:
  barycenter_ned: [-5.0, -100.0, 18.0]
  hand_offsets_ned: [[0.0, -15.0, -7.0], [0.0, 15.0, -7.0], [0.0, 0.0, 14.0]]
environment:
  current_ned: [-0.25, 0.5, 0.05]
  obstacles:
    - {id: cylinder, position_ned: [100.0, -10.0, 0.0], radius_m: 10.0, avoidance_radius_m: 20.0}
path: {type: spiral, p0: [0.0, -40.0, 35.0], a: 40.0, b: 20.0, length: 100.0}
formation:
  offsets_path: [[0.0, 10.0, 5.0], [0.0, -10.0, 5.0], [0.0, 0.0, -10.0]]
mission:
  duration_s: 400.0
