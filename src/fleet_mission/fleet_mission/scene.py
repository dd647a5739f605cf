"""The 3D scene as a viewer shows it, drawn from a bag with matplotlib (no viewer needed).

    python -m fleet_mission.scene BAG_DIR --out scene.png [--time S] [--vehicle auv0]

What Foxglove's 3D panel or RViz would draw in the fixed frame ``map`` (ENU, z up), from the
same messages: /tf_static places world_ned in map, /tf each vehicle's body, /fleet/markers the
hulls, slots, obstacles and COLAV pairs, /fleet/path the path. Left: the fleet and its
trajectories up to the time; right: one vehicle close up, its hull parts from the markers and
its body axes (FRD) from /tf, so heading and attitude can be checked by eye.

ROS-free (rosbags); :func:`render_scene` returns what it drew (positions in map) for tests.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

from auv_model.lauv import rotation_matrices
from fleet_common.frames import MAP_FRAME, WORLD_FRAME, body_frame

# visualization_msgs/Marker types drawn here.
ARROW, CUBE, SPHERE, CYLINDER, LINE_LIST = 0, 1, 2, 3, 5
NS = 1_000_000_000


def _q(rotation) -> np.ndarray:
    return np.array((rotation.w, rotation.x, rotation.y, rotation.z))


def _xyz(v) -> np.ndarray:
    return np.array((v.x, v.y, v.z))


def read_scene(bag_dir, t_s: Optional[float] = None) -> dict:
    """The messages a viewer would hold at sim time t_s (default: the end) of a sim-time or wall-time bag."""
    from fleet_analysis.bag_reader import BagReader
    t_ns = None if t_s is None else int(round(t_s * NS))
    static, tf, markers, path = {}, {}, None, None
    with BagReader(bag_dir) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic not in ('/tf', '/tf_static', '/fleet/markers', '/fleet/path'):
                continue
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == '/fleet/path':
                path = np.array([_xyz(p.pose.position) for p in msg.poses])
                continue
            stamps = [m.header.stamp for m in (msg.transforms if conn.topic != '/fleet/markers' else msg.markers)]
            stamp_ns = stamps[0].sec * NS + stamps[0].nanosec if stamps else 0
            if conn.topic == '/tf_static':
                static.update({(t.header.frame_id, t.child_frame_id): t.transform for t in msg.transforms})
            elif t_ns is None or stamp_ns <= t_ns:
                if conn.topic == '/tf':
                    for t in msg.transforms:
                        tf.setdefault(t.child_frame_id, []).append((stamp_ns, _xyz(t.transform.translation),
                                                                    _q(t.transform.rotation)))
                elif markers is None or stamp_ns >= markers[0]:
                    markers = (stamp_ns, msg.markers)
    if (MAP_FRAME, WORLD_FRAME) not in static:
        raise ValueError(f'{bag_dir}: no /tf_static {MAP_FRAME} -> {WORLD_FRAME}: cannot place the scene in map')
    return {'static': static, 'tf': tf, 'markers': markers, 'path': path}


def _to_map(static) -> callable:
    transform = static[(MAP_FRAME, WORLD_FRAME)]
    R, t = rotation_matrices(_q(transform.rotation))[0], _xyz(transform.translation)
    return lambda p_ned: np.asarray(p_ned, dtype=float) @ R.T + t


def _unit_shape(kind: int, n: int = 16) -> List[np.ndarray]:
    """Surfaces (3, m, k) of a unit primitive centred at the origin (extent 1 along each axis)."""
    u = np.linspace(0, 2 * np.pi, n)
    if kind == CYLINDER:
        z = np.array([-0.5, 0.5])
        return [np.array([0.5 * np.outer(np.cos(u), [1, 1]), 0.5 * np.outer(np.sin(u), [1, 1]),
                          np.outer(np.ones(n), z)])]
    if kind == SPHERE:
        v = np.linspace(0, np.pi, n // 2)
        return [0.5 * np.array([np.outer(np.cos(u), np.sin(v)), np.outer(np.sin(u), np.sin(v)),
                                np.outer(np.ones(n), np.cos(v))])]
    corners = np.array([[-0.5, 0.5]])
    faces = []
    for axis in range(3):           # a box as its three pairs of faces
        for side in (-0.5, 0.5):
            a, b = np.meshgrid(corners, corners)
            face = [None, None, None]
            others = [k for k in range(3) if k != axis]
            face[axis], face[others[0]], face[others[1]] = np.full_like(a, side), a, b
            faces.append(np.array(face))
    return faces


def _marker_surfaces(marker, to_map) -> List[np.ndarray]:
    R = rotation_matrices(_q(marker.pose.orientation))[0]
    scale, centre = _xyz(marker.scale), _xyz(marker.pose.position)
    out = []
    for surface in _unit_shape(marker.type):
        pts = (surface.reshape(3, -1).T * scale) @ R.T + centre
        out.append(to_map(pts).T.reshape(surface.shape))
    return out


def render_scene(bag_dir, png_path, t_s: Optional[float] = None, vehicle: str = 'auv0') -> dict:
    """Draw the scene at sim time t_s into png_path; returns {'time_s', 'vehicles_map': {name: (3,)}}."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    scene = read_scene(bag_dir, t_s)
    to_map = _to_map(scene['static'])
    poses = {child.split('/')[0]: track[-1] for child, track in scene['tf'].items() if track}
    if vehicle not in poses:
        raise ValueError(f'{bag_dir}: no /tf of {body_frame(vehicle)} up to that time')
    fig = plt.figure(figsize=(14, 6.5))
    whole, close = fig.add_subplot(1, 2, 1, projection='3d'), fig.add_subplot(1, 2, 2, projection='3d')
    drawn = _draw_fleet(whole, scene, to_map, poses)
    _draw_vehicle(close, scene, to_map, poses[vehicle], vehicle)
    t_draw = poses[vehicle][0] / NS
    fig.suptitle(f'{Path(bag_dir).parent.name or bag_dir}: the scene in map (ENU, z up) at t = {t_draw:.1f} s, '
                 'from /tf, /tf_static, /fleet/markers and /fleet/path')
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
    return {'time_s': t_draw, 'vehicles_map': drawn}


def _draw_fleet(ax, scene, to_map, poses) -> Dict[str, np.ndarray]:
    if scene['path'] is not None:
        p = to_map(scene['path'])
        ax.plot(*p.T, color='#4fa3ff', lw=1.2, label='path (/fleet/path)')
    drawn = {}
    for name, (_, position, _) in sorted(poses.items()):
        track = to_map(np.array([pos for _, pos, _ in scene['tf'][body_frame(name)]]))
        ax.plot(*track.T, lw=0.8, alpha=0.7)
        drawn[name] = to_map(position)
        ax.scatter(*drawn[name], s=25, color='#ffbf1a', edgecolor='k', zorder=5)
        ax.text(*(drawn[name] + [0, 0, 4]), name, fontsize=8)
    for marker in (scene['markers'][1] if scene['markers'] else []):
        if marker.ns == 'obstacles' or marker.ns == 'avoidance_radius':
            for s in _marker_surfaces(marker, to_map):
                ax.plot_wireframe(*s, color='#b03a3a' if marker.ns == 'obstacles' else '#ff6060',
                                  alpha=0.5 if marker.ns == 'obstacles' else 0.2, lw=0.5)
        elif marker.ns == 'formation_slot' and marker.color.a > 0:
            ax.scatter(*to_map(_xyz(marker.pose.position)), marker='s', s=30, facecolor='none', edgecolor='g')
        elif marker.ns == 'colav_pairs':
            ends = to_map(np.array([_xyz(p) for p in marker.points])).reshape(-1, 2, 3)
            for a, b in ends:
                if np.linalg.norm(b - a) > 0:
                    ax.plot(*np.array([a, b]).T, color='r', lw=2)
    ax.set_xlabel('east [m]')
    ax.set_ylabel('north [m]')
    ax.set_zlabel('up [m]')
    ax.set_title('fleet: vehicles (/tf), slots (squares), obstacles, COLAV pairs (red)')
    _equal_axes(ax, np.array(list(drawn.values())), pad=30.0)
    return drawn


def _draw_vehicle(ax, scene, to_map, pose, name):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    _, position, q = pose
    parts = [m for m in (scene['markers'][1] if scene['markers'] else [])
             if m.ns.startswith('vehicle_') and m.ns != 'vehicle_name' and m.id == int(name.lstrip('auv') or 0)]
    for marker in parts:
        color = (marker.color.r, marker.color.g, marker.color.b)
        for s in _marker_surfaces(marker, to_map):
            if marker.type == CUBE:
                ax.add_collection3d(Poly3DCollection([s.reshape(3, -1).T[[0, 1, 3, 2]]], color=color, alpha=0.9))
            else:
                ax.plot_surface(*s, color=color, alpha=0.9, linewidth=0)
    R = rotation_matrices(q)[0]
    origin = to_map(position)
    for axis, label, color in zip(np.eye(3), ('x fwd', 'y stbd', 'z down'), ('r', 'g', 'b')):
        tip = to_map(position + 0.8 * R @ axis)
        ax.plot(*np.array([origin, tip]).T, color=color, lw=2)
        ax.text(*tip, label, color=color, fontsize=8)
    ax.set_title(f'{name} close up: hull from /fleet/markers, body axes (FRD) from /tf')
    ax.set_xlabel('east [m]')
    ax.set_ylabel('north [m]')
    ax.set_zlabel('up [m]')
    _equal_axes(ax, origin[None, :], pad=0.9)


def _equal_axes(ax, points: np.ndarray, pad: float) -> None:
    lo, hi = points.min(axis=0) - pad, points.max(axis=0) + pad
    half = 0.5 * np.max(hi - lo)
    mid = 0.5 * (lo + hi)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='python -m fleet_mission.scene', description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', help='a mission bag (runs/<name>/bag)')
    parser.add_argument('--out', required=True, help='PNG to write')
    parser.add_argument('--time', type=float, default=None, help='sim time [s] (default: the end)')
    parser.add_argument('--vehicle', default='auv0', help='the vehicle drawn close up')
    args = parser.parse_args(argv)
    try:
        drawn = render_scene(args.bag, args.out, args.time, args.vehicle)
    except (ValueError, OSError) as err:
        print(f'fleet_mission.scene: {err}', file=sys.stderr)
        return 1
    print(f'{args.out}: t = {drawn["time_s"]:.1f} s, {len(drawn["vehicles_map"])} vehicles')
    return 0


if __name__ == '__main__':
    sys.exit(main())
