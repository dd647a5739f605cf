"""What a LAUV looks like, for viewers only: hull dimensions as a few primitives and a URDF.

The dynamics never use these numbers (lauv.py works from the coefficients of the parameter
set). They are those of the LAUV the parameter sets describe: a torpedo 1.1 m long and
0.15 m in diameter (da Silva et al., MMAR 2007; such a hull displaces about the 18 kg at which
the nominal set is neutrally buoyant), with four tail fins in a cross: the rudder pair
(vertical) and the stern planes (horizontal).

The vehicle is drawn as a cylinder with a round nose and two thin plates crossing at the tail
(the fins), the same parts in /fleet/markers and in the URDF. Body frame FRD (x forward,
y starboard, z down), origin at the middle of the hull (the model puts its origin at the
centre of buoyancy, 1 cm above the centre of gravity).
"""
from __future__ import annotations

import dataclasses
import math
from typing import List

import numpy as np

from .lauv import euler_from_quat, quat_multiply, rotation_matrices

#: Rotation taking a primitive's z axis (cylinder axis) to the body x axis: +90 deg about y.
Q_Z_TO_X = np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0])
_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


@dataclasses.dataclass(frozen=True)
class LauvGeometry:
    length_m: float = 1.1        # nose tip to tail
    diameter_m: float = 0.15
    fin_span_m: float = 0.08     # beyond the hull, each side
    fin_chord_m: float = 0.08
    fin_thickness_m: float = 0.006


LAUV = LauvGeometry()


@dataclasses.dataclass(frozen=True)
class Part:
    """One primitive in the body frame: ``kind`` cylinder (axis along its z), sphere or box;
    ``size`` its extent along its own x, y, z [m]; it sits at ``offset_body`` rotated by
    ``q_body`` ([w, x, y, z], part -> body)."""

    name: str
    kind: str
    offset_body: np.ndarray
    q_body: np.ndarray
    size: np.ndarray
    material: str


def parts(g: LauvGeometry = LAUV) -> List[Part]:
    """Hull (cylinder from the tail to the nose's centre), nose (sphere), rudders and stern
    planes (one plate each, through the hull at the tail)."""
    r, half = 0.5 * g.diameter_m, 0.5 * g.length_m
    hull_length = g.length_m - r
    fin_x = -half + 0.5 * g.fin_chord_m + 0.02
    fin_reach = g.diameter_m + 2.0 * g.fin_span_m
    return [
        Part('hull', 'cylinder', np.array([-half + 0.5 * hull_length, 0.0, 0.0]), Q_Z_TO_X,
             np.array([g.diameter_m, g.diameter_m, hull_length]), 'hull'),
        Part('nose', 'sphere', np.array([half - r, 0.0, 0.0]), _IDENTITY,
             np.array([g.diameter_m] * 3), 'nose'),
        Part('rudders', 'box', np.array([fin_x, 0.0, 0.0]), _IDENTITY,
             np.array([g.fin_chord_m, g.fin_thickness_m, fin_reach]), 'fin'),
        Part('stern_planes', 'box', np.array([fin_x, 0.0, 0.0]), _IDENTITY,
             np.array([g.fin_chord_m, fin_reach, g.fin_thickness_m]), 'fin'),
    ]


@dataclasses.dataclass(frozen=True)
class PartFrames:
    """What part_poses_ned needs of a list of parts, made once (part_frames)."""

    offsets_body: np.ndarray       # (parts, 3)
    q_product: np.ndarray          # (parts, 4, 4): q (x) q_body of part p = q @ q_product[p]


def part_frames(vehicle_parts: List[Part]) -> PartFrames:
    """The parts' offsets, and their rotations as matrices: q (x) p is linear in q, row a of the
    matrix is e_a (x) p."""
    unit = np.eye(4)
    return PartFrames(np.array([part.offset_body for part in vehicle_parts]),
                      np.array([quat_multiply(unit, np.tile(part.q_body, (4, 1))) for part in vehicle_parts]))


def part_poses_ned(frames: PartFrames, eta_ned: np.ndarray, q_ned_body: np.ndarray):
    """Where each part of n vehicles is, part by part: (positions (parts * n, 3), q_ned_part
    (parts * n, 4)), with p = eta + R(q) offset_body and q_ned_part = q (x) q_body; ``frames``
    are the parts' part_frames (made once by whoever publishes often)."""
    positions = eta_ned[None] + np.einsum('nij,pj->pni', rotation_matrices(q_ned_body), frames.offsets_body)
    q = np.einsum('nj,pjk->pnk', q_ned_body, frames.q_product)
    return positions.reshape(-1, 3), q.reshape(-1, 4)


def urdf(g: LauvGeometry = LAUV, name: str = 'lauv') -> str:
    """A URDF of the vehicle: link ``base_link_frd`` (the body frame of every message) with the
    parts as visuals, and ``base_link`` (REP-103 FLU) fixed to it. Viewers attach it to each
    vehicle with the frame prefix ``<vehicle>/``; the transforms come from /tf."""
    visuals = [_visual(part) for part in parts(g)]
    return '\n'.join([
        '<?xml version="1.0"?>',
        f'<robot name="{name}">',
        '  <material name="hull"><color rgba="1.0 0.75 0.1 1.0"/></material>',
        '  <material name="nose"><color rgba="0.15 0.15 0.15 1.0"/></material>',
        '  <material name="fin"><color rgba="0.25 0.25 0.25 1.0"/></material>',
        '  <link name="base_link_frd">', *visuals, '  </link>',
        '  <link name="base_link"/>',
        '  <joint name="frd_to_flu" type="fixed">',
        '    <parent link="base_link_frd"/><child link="base_link"/>',
        f'    <origin xyz="0 0 0" rpy="{math.pi:.9f} 0 0"/>',
        '  </joint>',
        '</robot>', ''])


def _visual(part: Part) -> str:
    x, y, z = part.size
    geometry = {'cylinder': f'<cylinder radius="{0.5 * x:g}" length="{z:g}"/>',
                'sphere': f'<sphere radius="{0.5 * x:g}"/>',
                'box': f'<box size="{x:g} {y:g} {z:g}"/>'}[part.kind]
    # URDF's rpy is the ZYX convention of euler_from_quat (R = Rz(yaw) Ry(pitch) Rx(roll)).
    roll, pitch, yaw = (float(a[0]) for a in euler_from_quat(part.q_body[None, :]))
    ox, oy, oz = part.offset_body
    return (f'    <visual name="{part.name}"><origin xyz="{ox:g} {oy:g} {oz:g}" '
            f'rpy="{roll:.9f} {pitch:.9f} {yaw:.9f}"/>'
            f'<geometry>{geometry}</geometry><material name="{part.material}"/></visual>')
