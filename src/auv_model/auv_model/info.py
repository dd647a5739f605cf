"""lauv_model_info: print what a vehicle parameter file implies (mass matrix, speeds, limits).

    ros2 run auv_model lauv_model_info config/vehicles/lauv_nominal.yaml
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from .lauv import FleetState, LauvModel
from .params import load_params


def steady_surge_speed(model: LauvModel, thrust_n: float, seconds: float = 120.0) -> float:
    """Integrate straight, level flight at constant thrust until the surge speed settles."""
    state = FleetState.from_euler(np.zeros((1, 3)), nu_r_body=(0.5, 0.0, 0.0))
    tau = np.array([[thrust_n, 0.0, 0.0]])
    state = model.rk4_substeps(state, tau, 0.05, int(seconds / 0.05), np.zeros(3), 'moments')
    return float(state.nu_r_body[0, 0])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='lauv_model_info', description=__doc__.split('\n\n')[0])
    parser.add_argument('params_file', help='a config/vehicles/*.yaml parameter file')
    args = parser.parse_args(rclpy_free_args(argv))
    try:
        params = load_params(args.params_file)
    except (OSError, ValueError) as err:
        print(f'lauv_model_info: {err}', file=sys.stderr)
        return 2
    model = LauvModel(params)
    np.set_printoptions(precision=3, suppress=True, linewidth=120)
    print(f'model {params.name}: m = {params.mass_kg:g} kg, W = {params.weight_n:g} N, B = {params.buoyancy_n:g} N')
    print('mass matrix M = M_RB + M_A:')
    print(model.M)
    for thrust in (2.0, 5.0, params.thrust_max_n):
        print(f'steady surge speed at T = {thrust:5.2f} N: {steady_surge_speed(model, thrust):.3f} m/s')
    limits = model.fin_moment_limits(np.array([0.5, 1.0, 1.5]))
    for u, (m_lim, n_lim) in zip((0.5, 1.0, 1.5), limits):
        print(f'fin moment limits at u_r = {u:.1f} m/s: |M| <= {m_lim:.3f} N m, |N| <= {n_lim:.3f} N m')
    return 0


def rclpy_free_args(argv):
    """Drop ROS arguments so `ros2 run ... --ros-args ...` does not confuse argparse."""
    argv = list(sys.argv[1:] if argv is None else argv)
    return argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv


if __name__ == '__main__':
    sys.exit(main())
