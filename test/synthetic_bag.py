"""A synthetic mission bag whose every value is known in closed form: a workspace test helper, read by
the metric tests (src/fleet_analysis/test/test_report.py) and the report command test of fleet_mission.


The mission (sim time 0..120 s, one sample every 0.2 s, wall clock 4x slower):
* auv0 body (t, -20 + 0.25 t, 3), auv1 (t, 0, 0), auv2 (t, 20, 0) [NED]; every hand
  point is the body origin + (1, 0.5, 0). auv0-auv1 distance sqrt((0.25 t - 20)^2 + 9):
  minimum 3 m at t = 80 s.
* Obstacle "ship": estimate at t=0: axis (40, 30), velocity (0.5, 0) m/s, radius 3 m,
  avoidance radius 13 m; estimate at t=60: stopped at (70, 30). Closest: auv2, lateral
  10 m (body) / 9.5 m (hand) -> clearance 7.0 m at t=70 (body), 6.5 m at t=69 (hand).
* Rates: auv0 p = 0.05; auv1 q = 0.4 at t=10 only (before 30 s), else 0.02;
  auv2 r = -0.3 at t=50. Pitch 12 deg (auv1, 20 <= t < 30), roll 5 deg (auv2, t = 40).
* Status: COLAV for 70 <= t < 90, obstacle avoidance for 50 <= t < 60 and 100 <= t < 110;
  formation error 5 exp(-t/20); path error 2 m, 0.25 m from t = 100.
* hand_state: auv0 thrust saturated 0 <= t < 10; auv1 pitch saturated 20 <= t < 25;
  auv2 yaw saturated 30 <= t < 32 and pitch 31 <= t < 33; auv1 failsafe 100 <= t < 101.
  Water-relative hand velocity x2: auv0 (0.5, 0, 0), auv1 (0.6, 0.8, 0), auv2 (0, 0, 0.01 t) m/s.
* With ``navigation_error`` (name, t) -> NED offset: the above is the ground truth
  (/<v>/ground_truth/odom), and /<v>/odom and hand_state (what the vehicle believed) are moved by
  the offset (same attitude), so every metric of the truth stays the one listed here.
"""
import math

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.rosbag2 import StoragePlugin, Writer

DT = 0.2
N = 601                       # k = 0..600 -> t = 0..120 s
RTF = 4.0
WALL0 = 1_700_000_000_000_000_000
STATE_WALL0 = WALL0 + 1_000_000_000   # latched messages arrive 1 s before the state
VEHICLES = ['auv0', 'auv1', 'auv2']
HAND_OFFSET = np.array([1.0, 0.5, 0.0])

_NUMPY = {'float64': np.float64, 'float32': np.float32, 'bool': np.bool_, 'int8': np.int8,
          'uint8': np.uint8, 'int16': np.int16, 'uint16': np.uint16, 'int32': np.int32,
          'uint32': np.uint32, 'int64': np.int64, 'uint64': np.uint64, 'byte': np.uint8,
          'char': np.uint8, 'octet': np.uint8}


def _default(store, fielddef):
    nodetype, detail = fielddef
    if nodetype == Nodetype.BASE:
        base = detail[0]
        return '' if base == 'string' else False if base == 'bool' else (
            0.0 if base.startswith('float') else 0)
    if nodetype == Nodetype.NAME:
        return make(store, detail)
    inner, size = detail
    numeric = inner[0] == Nodetype.BASE and inner[1][0] in _NUMPY
    if nodetype == Nodetype.ARRAY:
        return np.zeros(size, dtype=_NUMPY[inner[1][0]]) if numeric else [
            _default(store, inner) for _ in range(size)]
    return np.zeros(0, dtype=_NUMPY[inner[1][0]]) if numeric else []


def make(store, msgtype, **values):
    """A message of the typestore with defaults for every field not given."""
    _, fields = store.fielddefs[msgtype]
    args = {name: values[name] if name in values else _default(store, fdef) for name, fdef in fields}
    return store.types[msgtype](**args)


def _header(store, t):
    sec = int(math.floor(t + 1e-9))
    stamp = make(store, 'builtin_interfaces/msg/Time', sec=sec, nanosec=int(round((t - sec) * 1e9)))
    return make(store, 'std_msgs/msg/Header', stamp=stamp, frame_id='world_ned')


def _point(store, p, typ='geometry_msgs/msg/Point'):
    return make(store, typ, x=float(p[0]), y=float(p[1]), z=float(p[2]))


def body_position(name, t):
    return {'auv0': np.array([t, -20 + 0.25 * t, 3.0]), 'auv1': np.array([t, 0.0, 0.0]),
            'auv2': np.array([t, 20.0, 0.0])}[name]


def hand_velocity_water(name, t):
    return {'auv0': np.array([0.5, 0.0, 0.0]), 'auv1': np.array([0.6, 0.8, 0.0]),
            'auv2': np.array([0.0, 0.0, 0.01 * t])}[name]


def _quat_pitch_roll(pitch_deg, roll_deg):
    if pitch_deg:
        a = math.radians(pitch_deg) / 2
        return (0.0, math.sin(a), 0.0, math.cos(a))
    if roll_deg:
        a = math.radians(roll_deg) / 2
        return (math.sin(a), 0.0, 0.0, math.cos(a))
    return (0.0, 0.0, 0.0, 1.0)


def _odom(store, name, k, offset=(0.0, 0.0, 0.0)):
    t = k * DT
    rates = [0.0, 0.0, 0.0]
    pitch = roll = 0.0
    if name == 'auv0':
        rates[0] = 0.05
    if name == 'auv1':
        rates[1] = 0.4 if k == 50 else 0.02
        pitch = 12.0 if 100 <= k < 150 else 0.0
    if name == 'auv2':
        rates[2] = -0.3 if k == 250 else 0.0
        roll = 5.0 if k == 200 else 0.0
    qx, qy, qz, qw = _quat_pitch_roll(pitch, roll)
    pose = make(store, 'geometry_msgs/msg/Pose', position=_point(store, body_position(name, t) + offset),
                orientation=make(store, 'geometry_msgs/msg/Quaternion', x=qx, y=qy, z=qz, w=qw))
    twist = make(store, 'geometry_msgs/msg/Twist',
                 linear=_point(store, (1.0, 0.0, 0.0), 'geometry_msgs/msg/Vector3'),
                 angular=_point(store, rates, 'geometry_msgs/msg/Vector3'))
    return make(store, 'nav_msgs/msg/Odometry', header=_header(store, t),
                child_frame_id=f'{name}/base_link_frd',
                pose=make(store, 'geometry_msgs/msg/PoseWithCovariance', pose=pose),
                twist=make(store, 'geometry_msgs/msg/TwistWithCovariance', twist=twist))


def _hand(store, name, k, offset=(0.0, 0.0, 0.0)):
    t = k * DT
    saturated = np.array([name == 'auv0' and k < 50,
                          (name == 'auv1' and 100 <= k < 125) or (name == 'auv2' and 155 <= k < 165),
                          name == 'auv2' and 150 <= k < 160], dtype=bool)
    return make(store, 'fleet_msgs/msg/HandState', header=_header(store, t),
                position_ned=_point(store, body_position(name, t) + HAND_OFFSET + offset),
                velocity_water_ned=_point(store, hand_velocity_water(name, t), 'geometry_msgs/msg/Vector3'),
                thrust_n=20.0, saturated=saturated,
                failsafe=bool(name == 'auv1' and 500 <= k < 505))


def _status(store, k):
    t = k * DT
    barycenter = np.mean([body_position(n, t) for n in VEHICLES], axis=0)
    return make(store, 'fleet_msgs/msg/FleetStatus', header=_header(store, t),
                vehicle_names=list(VEHICLES), xi=t, barycenter_ned=_point(store, barycenter),
                path_point_ned=_point(store, (t, 0.0, 0.0)),
                path_error_m=2.0 if k < 500 else 0.25,
                formation_error_m=5.0 * math.exp(-t / 20.0),
                formation_error_per_vehicle_m=np.zeros(3),
                min_inter_vehicle_distance_m=3.5,
                colav_active=bool(350 <= k < 450),
                formation_active=True, path_following_active=True,
                obstacle_avoidance_active=bool(250 <= k < 300 or 500 <= k < 550),
                avoided_obstacle_id='ship' if (250 <= k < 300 or 500 <= k < 550) else '',
                stale_vehicles=['auv2'] if k == 7 else [], rejected_messages=3)


def _obstacles(store, t, position, velocity):
    track = make(store, 'fleet_msgs/msg/ObstacleTrack', header=_header(store, t), id='ship',
                 position_ned=_point(store, position),
                 velocity_ned=_point(store, velocity, 'geometry_msgs/msg/Vector3'),
                 radius_m=3.0, avoidance_radius_m=13.0)
    return make(store, 'fleet_msgs/msg/ObstacleTrackArray', header=_header(store, t),
                obstacles=[track])


def _path(store):
    poses = [make(store, 'geometry_msgs/msg/PoseStamped', header=_header(store, 0.0),
                  pose=make(store, 'geometry_msgs/msg/Pose',
                            position=_point(store, (x, 0.0, 0.0)),
                            orientation=make(store, 'geometry_msgs/msg/Quaternion', w=1.0)))
             for x in np.linspace(0.0, 150.0, 31)]
    return make(store, 'nav_msgs/msg/Path', header=_header(store, 0.0), poses=poses)


def state_wall_ns(k):
    return STATE_WALL0 + int(round(k * DT / RTF * 1e9))


def write_synthetic_bag(store, path, vehicles=VEHICLES, steps=N, odom=True, hand=True,
                        status=True, obstacles=True, navigation_error=None):
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_custom_data('scenario', 'synthetic')
    if navigation_error is not None:
        writer.set_custom_data('hand_length_m', '1.0')
    writer.open()

    def conn(topic, msgtype):
        return writer.add_connection(topic, msgtype, typestore=store)

    def put(connection, log_ns, msg):
        writer.write(connection, log_ns, store.serialize_cdr(msg, connection.msgtype))

    if obstacles:
        c_obs = conn('/obstacles', 'fleet_msgs/msg/ObstacleTrackArray')
        c_path = conn('/fleet/path', 'nav_msgs/msg/Path')
        put(c_obs, WALL0, _obstacles(store, 0.0, (40.0, 30.0, 0.0), (0.5, 0.0, 0.0)))
        put(c_path, WALL0, _path(store))
    c_odom = {v: conn(f'/{v}/odom', 'nav_msgs/msg/Odometry') for v in vehicles} if odom else {}
    c_hand = {v: conn(f'/{v}/hand_state', 'fleet_msgs/msg/HandState') for v in vehicles} if hand else {}
    c_truth = {v: conn(f'/{v}/ground_truth/odom', 'nav_msgs/msg/Odometry') for v in vehicles} \
        if navigation_error is not None else {}
    c_status = conn('/fleet/status', 'fleet_msgs/msg/FleetStatus') if status else None
    c_clock = conn('/clock', 'rosgraph_msgs/msg/Clock')
    for k in range(steps):
        wall = state_wall_ns(k)
        for v in vehicles:
            offset = np.zeros(3) if navigation_error is None else np.asarray(navigation_error(v, k * DT), float)
            if odom:
                put(c_odom[v], wall, _odom(store, v, k, offset))
            if v in c_truth:
                put(c_truth[v], wall, _odom(store, v, k))
            if hand:
                put(c_hand[v], wall, _hand(store, v, k, offset))
        if status:
            put(c_status, wall, _status(store, k))
        put(c_clock, wall, make(store, 'rosgraph_msgs/msg/Clock', clock=_header(store, k * DT).stamp))
        if obstacles and k == 300:  # a new estimate at t = 60 s: the ship has stopped
            put(c_obs, wall, _obstacles(store, 60.0, (70.0, 30.0, 0.0), (0.0, 0.0, 0.0)))
    writer.close()
    return path
