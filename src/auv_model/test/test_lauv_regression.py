"""Golden-output regression: the LAUV model must keep giving the same numbers (up to rounding).

The reference file ``data/lauv_regression.json`` was written by the model as it was before the
call-count optimisation of ``lauv.py`` (run this file as a script with ``--write`` to regenerate it,
which should only be done for an intentional change of the physics). Each scenario integrates a fleet
(n = 1, 3, 7) for 3 s the way the simulator does: every 0.1 s the raw commands are clipped to the
actuator limits at the current surge speed (``clip_inputs``) and held for 10 RK4 substeps of 10 ms.
The raw commands are near or beyond saturation and change sign, so fins/moments, thrust clipping,
the current and both parameter sets are exercised. The controller-side entry points
(``coriolis_damping_restoring``, ``zeta_dot``, ``state_derivative``, ``rotation_matrices``) and a
single negative-dt ``rk4_step`` are pinned too.

Initial states and commands are closed-form (no random generator), so they do not depend on numpy's
generator streams.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parent / "data" / "lauv_regression.json"
CONFIG_DIR = Path(__file__).resolve().parents[3] / "config" / "vehicles"

SIZES = (1, 3, 7)
PARAM_SETS = ("lauv_nominal", "lauv_vsim")
ACTS = ("moments", "fins")
CURRENTS = {"still": None, "current": [0.1, 0.25, 0.05]}
PERIODS = 30            # 3 s of 0.1 s periods
SUBSTEPS = 10
DT = 0.01
RTOL = 1e-10


def _initial_state(n):
    from auv_model.lauv import FleetState

    k = np.arange(n, dtype=float)
    eta = np.column_stack([10.0 * k, -5.0 + 3.0 * k, 20.0 + np.sin(k)])
    roll = 0.3 * np.sin(1.3 * k + 0.2)
    pitch = 0.25 * np.cos(0.7 * k + 0.1)
    yaw = 0.9 * k - 1.0
    nu = np.column_stack([0.6 + 0.15 * k, 0.1 * np.cos(k), -0.05 * np.sin(2 * k)])
    om = np.column_stack([0.2 * np.sin(k + 0.5), 0.05 * np.cos(3 * k), -0.1 + 0.03 * k])
    return FleetState.from_euler(eta, roll, pitch, yaw, nu_r_body=nu, omega_body=om)


def _raw_command(model, state, period):
    """Raw tau (n, 3) around saturation: thrust 0.9..1.2 x T_max, moments 0.8..1.3 x the fin limit."""
    n = state.n
    k = np.arange(n, dtype=float)
    t = 0.1 * period
    lim = model.fin_moment_limits(state.nu_r_body[:, 0])
    thrust = model.params.thrust_max_n * (1.05 + 0.15 * np.sin(2.1 * t + k))
    pitch = lim[:, 0] * 1.05 * np.sign(np.sin(1.7 * t + 0.5 * k) + 0.3) * (1.0 + 0.25 * np.cos(3.1 * t + k))
    yaw = lim[:, 1] * 1.05 * np.sign(np.cos(1.1 * t + 0.7 * k) - 0.2) * (1.0 + 0.25 * np.sin(2.3 * t - k))
    return np.column_stack([thrust, pitch, yaw])


def _run_fleet(model, n, actuation, current):
    s = _initial_state(n)
    for period in range(PERIODS):
        tau, _ = model.clip_inputs(_raw_command(model, s, period), s.nu_r_body[:, 0])
        s = model.rk4_substeps(s, tau, DT, SUBSTEPS, current, actuation)
    return s.to_array()


def _probe_state(n=5):
    """A fixed non-trivial fleet state (unit quaternions) for the one-shot entry points."""
    from auv_model.lauv import FleetState, normalize

    k = np.arange(n, dtype=float)
    q = normalize(np.column_stack([1.0 + 0.1 * k, 0.3 * np.sin(k + 1), -0.2 * np.cos(2 * k), 0.4 - 0.1 * k]))
    nu = np.column_stack([1.5 * np.cos(k), 0.4 * np.sin(k + 2), -0.3 * np.cos(3 * k + 1)])
    om = np.column_stack([0.4 * np.sin(2 * k), -0.3 * np.cos(k + 0.3), 0.25 * np.sin(k - 1)])
    return FleetState(np.column_stack([k, -k, 2 * k]), q, nu, om)


def compute_all():
    from auv_model.lauv import LauvModel, rotation_matrices
    from auv_model.params import load_params

    out = {}
    for pname in PARAM_SETS:
        model = LauvModel(load_params(CONFIG_DIR / f"{pname}.yaml"))
        for n in SIZES:
            for act in ACTS:
                for cname, cur in CURRENTS.items():
                    out[f"rk4/{pname}/n{n}/{act}/{cname}"] = _run_fleet(model, n, act, cur)
        s = _probe_state()
        tau = np.column_stack([np.linspace(0, 9, s.n), np.linspace(-2, 2, s.n), np.linspace(1.5, -1.5, s.n)])
        R = rotation_matrices(s.q_ned_body)
        out[f"R/{pname}"] = R.reshape(s.n, 9)
        out[f"n/{pname}"] = model.coriolis_damping_restoring(R, s.nu_r_body, s.omega_body)
        for act in ACTS:
            out[f"zeta_dot/{pname}/{act}"] = model.zeta_dot(R, s.nu_r_body, s.omega_body, tau, act)
            d = model.state_derivative(s, tau, current_ned=[0.2, -0.1, 0.03], actuation=act)
            out[f"state_derivative/{pname}/{act}"] = np.hstack(list(d))
            back = model.rk4_step(s, tau, -0.02, current_ned=[0.2, -0.1, 0.03], actuation=act)
            out[f"rk4_back/{pname}/{act}"] = back.to_array()
        long_run = model.rk4_substeps(_initial_state(3), [6.0, 0.3, -0.3], DT, 300, [0.0, 0.2, 0.0], "fins")
        out[f"rk4_long/{pname}"] = long_run.to_array()
    return out


def _load_reference():
    with open(DATA) as f:
        return {k: np.array(v) for k, v in json.load(f).items()}


@pytest.fixture(scope="module")
def reference():
    return _load_reference()


@pytest.fixture(scope="module")
def current_outputs():
    return compute_all()


def test_reference_covers_every_case(reference, current_outputs):
    assert sorted(reference) == sorted(current_outputs)


@pytest.mark.parametrize("key", sorted(_load_reference()) if DATA.exists() else [])
def test_matches_reference(key, reference, current_outputs):
    ref = reference[key]
    # rtol relative to each element, atol relative to each column's scale (positions are ~10-60 m)
    scale = np.maximum(1.0, np.abs(ref).max(axis=0, keepdims=True))
    err = np.abs(current_outputs[key] - ref)
    assert np.all(err <= RTOL * (np.abs(ref) + scale)), (key, err.max())


def _write():
    DATA.parent.mkdir(exist_ok=True)
    data = {k: v.tolist() for k, v in compute_all().items()}   # float repr round-trips exactly
    with open(DATA, "w") as f:
        json.dump(data, f, indent=0)
    print(f"wrote {len(data)} reference arrays to {DATA}")


if __name__ == "__main__":
    if "--write" in sys.argv:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
        _write()
    else:
        print(__doc__)
