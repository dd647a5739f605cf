"""Hand-point kinematics (paper eq. (16)), shared by the controller and the supervisor.

x1 = eta + R L,  L = [h, 0, 0]: the hand point, h metres ahead of the body origin.
Its velocity is R (nu + omega x L) for any body velocity nu: with the ground-referenced
nu from odometry this is dx1/dt (what the supervisor needs); with the water-relative
nu_r it is x2 (what the hand-position controller linearizes), so dx1/dt = x2 + V_c (17a).
"""
from __future__ import annotations

import functools

import numpy as np

from .lauv import rotation_matrices


@functools.lru_cache(maxsize=16)          # a process uses one or two hand lengths
def omega_cross_hand_matrix(h: float) -> np.ndarray:
    """K (3, 3) with omega @ K = omega x L, L = [h, 0, 0]: h [0, r, -q] (read-only)."""
    k = np.zeros((3, 3))
    k[2, 1] = h          # r -> h r in sway
    k[1, 2] = -h         # q -> -h q in heave
    k.setflags(write=False)
    return k


def hand_point_and_velocity(R_ned_body, eta_ned, nu_body, omega_body, h: float):
    """(n,3,3), (n,3), (n,3), (n,3), h -> hand position (n,3), hand velocity (n,3), in world_ned."""
    R = np.asarray(R_ned_body, dtype=float)
    x1 = np.asarray(eta_ned, dtype=float) + h * R[:, :, 0]
    v_body = np.asarray(nu_body, dtype=float) + np.asarray(omega_body, dtype=float) @ omega_cross_hand_matrix(h)
    return x1, np.einsum('nij,nj->ni', R, v_body)   # einsum: each row's rounding is the same for any n


def body_origin_from_hand(R_ned_body, x1_ned, h: float):
    """Inverse of the position transform: eta = x1 - R L."""
    R = np.asarray(R_ned_body, dtype=float)
    return np.asarray(x1_ned, dtype=float) - h * R[:, :, 0]


def unit_quaternions(q_wxyz) -> np.ndarray:
    """(n,4) quaternions scaled to unit norm (odometry carries them normalized up to rounding)."""
    q = np.asarray(q_wxyz, dtype=float)
    return q / np.sqrt(np.einsum('ij,ij->i', q, q))[:, None]


def hand_points_from_odometry(eta_ned, q_ned_body, nu_body, omega_body, h: float):
    """Hand positions and ground velocities (16) of the fleet from its odometry, as the supervisor
    computes them: the odometry's nu is ground-referenced, so the velocity is dx1/dt."""
    return hand_point_and_velocity(rotation_matrices(q_ned_body), eta_ned, nu_body, omega_body, h)
