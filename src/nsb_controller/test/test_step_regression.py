"""Pins NsbSupervisor.step outputs on fixed input sequences.

The reference values were computed with the implementation before the
performance rewrite (small-array numpy calls replaced by float / vectorized
code); any change beyond floating-point rounding shows up here (rtol 1e-9).

The cases cover: free flight on the paper spiral; obstacle avoidance (c1 and
paper cone profiles, tangent and v_rel side references, both sides, several
obstacles appearing, switching and vanishing, the c1 blend band, barycenter
inside the disc); COLAV with one and with several pairs, three collinear
vehicles with all pairs active (rank-deficient J1); stale vehicles next to
movable ones (N12 with immovable rows), active-set changes, all stale and back,
a single active vehicle; a vertical speed limit; the straight, ellipse and helix
paths with 6 vehicles and varying dt.

Regenerate (only when a behaviour change is intended), from this directory:
    python test_step_regression.py > _step_reference.py
"""
import math

import numpy as np
import pytest

from nsb_controller.nsb import MissionConfig, NsbSupervisor

OFF3 = [[0, 10, 5], [0, -10, 5], [0, 0, -10]]
SPIRAL = {"type": "spiral", "p0": [0, -40, 35], "a": 40, "b": 20, "length": 100}
OFF6 = [[6, 0, 0], [-6, 0, 0], [0, 6, 2], [0, -6, 2], [3, 3, -2], [-3, -3, -2]]

# fields compared: (n,3) arrays, then 3-vectors and scalars; v3 and N12 v3 are one row
# broadcast to the active vehicles (38), so only the first active row is kept
ARRAYS = ("mu_ned", "v1_ned", "v2_ned", "n1_v2_ned", "desired_positions_ned")
ROWS = ("v3_ned", "n12_v3_ned")
VALUES = ("xi", "xi_dot", "xi_ddot", "p_v_ned", "barycenter_ned", "formation_error",
          "formation_error_task", "path_error_path", "path_error", "v_los_ned", "dv_los_ned",
          "oa_alpha", "formation_radius")
FLAGS = ("colav_active", "formation_active", "path_active", "obstacle_avoidance_active",
         "oa_obstacle_index", "oa_obstacle_id", "oa_side", "oa_in_disc")


def _wiggle(n, k, scale):
    """Deterministic small perturbation (no RNG: streams may change across numpy versions)."""
    return scale * np.sin(1.7 * np.arange(3 * n).reshape(n, 3) + 0.9 * k)


def _case(name):
    """(config kwargs, list of step kwargs) for one case."""
    steps = []
    if name == "paper_free":
        cfg = dict(formation_offsets_path=OFF3, path=SPIRAL)
        base = np.array([-5.0, -100.0, 18.0]) + np.array([[0, -15, -7], [0, 15, -7], [0, 0, 14]])
        v = np.tile([1.0, 0.25, 0.05], (3, 1))
        for k in range(4):
            steps.append(dict(p=base + k * 0.1 * v + _wiggle(3, k, 0.2),
                              v=v + _wiggle(3, k + 5, 0.05), obstacles=None))
    elif name == "paper_obstacle":
        cfg = dict(formation_offsets_path=OFF3, path=SPIRAL)
        base = np.array([20.0, -75.0, 30.0]) + np.array(OFF3, float)
        v = np.tile([1.0, 0.1, 0.0], (3, 1))
        obs = [[45.0, -73.0, 30.0, -0.1, 0.05, 0.0, 5.0, 8.0]]
        for k in range(5):
            steps.append(dict(p=base + k * 0.1 * v + _wiggle(3, k, 0.1),
                              v=v + _wiggle(3, k + 2, 0.03), obstacles=obs))
    elif name == "oa_paper_vrel_multi":
        cfg = dict(formation_offsets_path=OFF3, path=SPIRAL, cone_profile="paper",
                   oa_side_reference="vrel", max_vertical_speed_mps=0.3)
        base = np.array([20.0, -75.0, 30.0]) + np.array(OFF3, float)
        v = np.tile([1.0, 0.0, 0.1], (3, 1))
        obs = [[40.0, -74.0, 30.0, 0.0, 0.0, 0.0, 4.0, 6.0],
               [38.0, -62.0, 30.0, 0.2, -0.1, 0.0, 3.0, 5.0],
               [35.0, -90.0, 30.0, 0.0, 0.3, 0.0, 2.0, 4.0]]
        for k in range(5):
            p = base + k * 2.0 * v + _wiggle(3, k, 0.1)
            steps.append(dict(p=p, v=v + _wiggle(3, k, 0.02), obstacles=obs,
                              obstacle_ids=[7, 3, 9]))
    elif name == "oa_switch":
        # obstacles appear and vanish: activation (side -1), switch to a more urgent one,
        # active obstacle removed while avoiding, then nothing left
        cfg = dict(formation_offsets_path=OFF3, path=SPIRAL)
        base = np.array([20.0, -75.0, 30.0]) + np.array(OFF3, float)
        v = np.tile([0.8, 0.6, 0.0], (3, 1))
        a = [40.0, -55.0, 30.0, 0.0, 0.0, 0.0, 5.0, 8.0]
        b = [30.0, -66.0, 30.0, 0.1, 0.0, 0.0, 2.0, 3.0]
        c = [45.0, -75.0, 30.0, 0.0, 0.0, 0.0, 2.0, 3.0]
        seq = [([a], [1]), ([a], [1]), ([a, b], [1, 2]), ([a, b, c], [1, 2, 3]), ([b, c], [2, 3]),
               ([c], [3]), (None, None)]
        for k, (obs, ids) in enumerate(seq):
            steps.append(dict(p=base + k * 0.5 * v + _wiggle(3, k, 0.1), v=v + _wiggle(3, k, 0.02),
                              obstacles=obs, obstacle_ids=ids))
    elif name == "oa_switch_paper_vrel":
        cfg = dict(formation_offsets_path=OFF3, path=SPIRAL, cone_profile="paper",
                   oa_side_reference="vrel")
        steps = _case("oa_switch")[1]
    elif name == "oa_blend":
        # chosen obstacle within the c1 Hermite blend band R < d < R + blend
        cfg = dict(formation_offsets_path=OFF3, path=SPIRAL)
        base = np.array([20.0, -75.0, 30.0]) + np.array(OFF3, float)
        v = np.tile([0.8, 0.6, 0.0], (3, 1))
        obs = [[36.544271909999, -62.091796067501, 30.0, 0.0, 0.0, 0.0, 5.0, 8.0]]
        for k in range(4):
            steps.append(dict(p=base + k * 0.3 * v + _wiggle(3, k, 0.1), v=v + _wiggle(3, k, 0.02),
                              obstacles=obs))
    elif name == "oa_inside_disc":
        cfg = dict(formation_offsets_path=OFF3, path=SPIRAL)
        base = np.array([20.0, -75.0, 30.0]) + np.array(OFF3, float)
        v = np.tile([0.8, 0.2, 0.0], (3, 1))
        obs = [[26.0, -74.0, 30.0, 0.0, 0.0, 0.0, 6.0, 9.0],
               [40.0, -60.0, 30.0, 0.0, 0.0, 0.0, 2.0, 3.0]]
        for k in range(4):
            steps.append(dict(p=base + k * 0.1 * v + _wiggle(3, k, 0.1),
                              v=v + _wiggle(3, k, 0.02), obstacles=obs))
    elif name == "colav_pair":
        cfg = dict(formation_offsets_path=OFF3, path=SPIRAL, d_colav=10.0)
        p0 = np.array([[0.0, -80.0, 30.0], [4.0, -78.0, 31.0], [0.0, -60.0, 20.0]])
        v = np.array([[0.5, 0.2, 0.0], [0.1, -0.3, 0.05], [1.0, 0.0, 0.0]])
        for k in range(4):
            steps.append(dict(p=p0 + k * 0.1 * v + _wiggle(3, k, 0.1), v=v, obstacles=None))
    elif name == "collinear_all_pairs":
        cfg = dict(formation_offsets_path=OFF3, path=SPIRAL, d_colav=10.0)
        p0 = np.array([[0.0, -80.0, 30.0], [0.0, -76.0, 30.0], [0.0, -72.0, 30.0]])
        v = np.array([[0.5, 0.2, 0.0], [0.1, -0.3, 0.05], [1.0, 0.0, 0.0]])
        for k in range(3):
            steps.append(dict(p=p0, v=v + _wiggle(3, k, 0.05), obstacles=None))
    elif name == "stale_mixed":
        cfg = dict(formation_offsets_path=OFF6, path=SPIRAL, d_colav=10.0)
        p0 = np.array([[0.0, -80.0, 30.0], [4.0, -78.0, 31.0], [0.0, -72.0, 29.0],
                       [-3.0, -85.0, 33.0], [8.0, -60.0, 25.0], [-6.0, -79.0, 27.0]])
        v = np.tile([0.8, 0.3, 0.0], (6, 1)) + _wiggle(6, 3, 0.1)
        masks = [[True] * 6, [True, False, True, True, True, False],
                 [True, False, True, True, True, False], [True, True, False, True, True, True],
                 [False] * 6, [True] * 6]
        for k, mask in enumerate(masks):
            steps.append(dict(p=p0 + k * 0.1 * v + _wiggle(6, k, 0.1), v=v, obstacles=None,
                              active_mask=mask))
    elif name == "single_active":
        cfg = dict(formation_offsets_path=OFF3, path=SPIRAL)
        base = np.array([-5.0, -100.0, 18.0]) + np.array(OFF3, float)
        v = np.tile([1.0, 0.25, 0.05], (3, 1))
        for k in range(3):
            steps.append(dict(p=base + _wiggle(3, k, 0.2), v=v, obstacles=None,
                              active_mask=[False, False, True]))
    elif name == "vertical_limit_straight":
        cfg = dict(formation_offsets_path=OFF3, max_vertical_speed_mps=0.1,
                   path={"type": "straight", "start": [0, 0, 50], "direction": [1, 0, -1]})
        p = np.array(OFF3, float) + [0, 0, 50.0]
        for k in range(3):
            steps.append(dict(p=p + _wiggle(3, k, 0.3), v=_wiggle(3, k + 1, 0.1), obstacles=None))
    elif name == "ellipse6":
        cfg = dict(formation_offsets_path=OFF6, d_colav=7.0,
                   path={"type": "ellipse", "center": [10, -20, 15], "semi_axes": [60, 25],
                         "yaw": 0.4})
        c, s = math.cos(0.4), math.sin(0.4)
        base = np.array([10 + 60 * c, -20 + 60 * s, 15.0]) + np.array(OFF6, float) * 0.9
        v = np.tile([-s, c, 0.0], (6, 1))
        for k in range(4):
            steps.append(dict(p=base + k * 0.1 * v + _wiggle(6, k, 0.3), v=v + _wiggle(6, k, 0.05),
                              obstacles=[[10 + 60 * c - 5 * s, -20 + 60 * s + 12 * c, 15.0,
                                          0.0, 0.0, 0.0, 2.0, 3.0]]))
    elif name == "helix6":
        cfg = dict(formation_offsets_path=OFF6, d_colav=9.0, xi0=0.3,
                   path={"type": "helix", "center": [0, 0, 50], "radius": 40.0,
                         "climb_per_rad": 3.0}, gains={"lambda_p2": 0.4, "v2_max": 0.5})
        base = np.array([40.0 * math.cos(0.3), 40.0 * math.sin(0.3), 49.0]) + np.array(OFF6, float)
        v = np.tile([-0.3, 1.0, -0.07], (6, 1))
        for k in range(4):
            steps.append(dict(p=base + k * 0.1 * v + _wiggle(6, k, 0.5), v=v + _wiggle(6, k, 0.1),
                              obstacles=None, dt=0.05 + 0.02 * k))
    else:
        raise KeyError(name)
    return cfg, steps


CASES = ("paper_free", "paper_obstacle", "oa_paper_vrel_multi", "oa_switch", "oa_switch_paper_vrel",
         "oa_blend", "oa_inside_disc", "colav_pair",
         "collinear_all_pairs", "stale_mixed", "single_active", "vertical_limit_straight",
         "ellipse6", "helix6")


def run_case(name):
    cfg, steps = _case(name)
    sup = NsbSupervisor(MissionConfig.from_dict(cfg))
    outs = []
    for st in steps:
        st = dict(st)
        p, v = st.pop("p"), st.pop("v")
        obstacles = st.pop("obstacles")
        dt = st.pop("dt", 0.1)
        outs.append(sup.step(p, v, obstacles, dt=dt, **st))
    return outs, sup


def summarize(outs, sup):
    """Per step {field: value}, plus the final (xi, p_v) state."""
    rows = []
    for o in outs:
        act = np.flatnonzero(o.active_mask)
        row = {f: np.asarray(getattr(o, f), float).ravel().tolist() for f in ARRAYS + VALUES}
        row.update({f: (getattr(o, f)[act[0]] if act.size else np.zeros(3)).tolist() for f in ROWS})
        row["flags"] = [int(getattr(o, f)) for f in FLAGS]
        row["colav_pairs"] = np.asarray(o.colav_pairs, int).ravel().tolist()
        rows.append(row)
    return {"steps": rows, "final": [float(sup.xi)] + sup.p_v_ned.tolist()}


def _close(got, ref, what):
    got, ref = np.asarray(got, float), np.asarray(ref, float)
    assert got.shape == ref.shape, what
    scale = float(np.max(np.abs(ref))) if ref.size else 0.0
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12 * max(scale, 1.0), err_msg=what)


@pytest.mark.parametrize("name", CASES)
def test_step_outputs_match_reference(name):
    from _step_reference import REFERENCE
    ref = REFERENCE[name]
    got = summarize(*run_case(name))
    assert len(got["steps"]) == len(ref["steps"])
    for k, (g, r) in enumerate(zip(got["steps"], ref["steps"])):
        assert g["flags"] == r["flags"], f"{name} step {k}: flags {FLAGS}"
        assert g["colav_pairs"] == r["colav_pairs"], f"{name} step {k}: colav_pairs"
        for f in ARRAYS + ROWS + VALUES:
            _close(g[f], r[f], f"{name} step {k}: {f}")
    _close(got["final"], ref["final"], f"{name}: final xi, p_v")


def test_cases_exercise_the_branches():
    """The reference cases keep covering OA, COLAV, stale vehicles and in-disc avoidance."""
    from _step_reference import REFERENCE
    flags = [dict(zip(FLAGS, s["flags"])) for name in CASES for s in REFERENCE[name]["steps"]]
    pairs = [len(s["colav_pairs"]) // 2 for name in CASES for s in REFERENCE[name]["steps"]]
    assert any(f["obstacle_avoidance_active"] for f in flags)
    assert any(f["oa_in_disc"] for f in flags)
    assert any(f["oa_side"] == -1 for f in flags) and any(f["oa_side"] == 1 for f in flags)
    assert max(pairs) >= 3
    assert any(not f["path_active"] for f in flags)
    assert any(f["path_active"] and not f["formation_active"] for f in flags)


def _format_reference(ref):
    """Compact module text: one line per step, 13 significant digits."""
    def num(x):
        return f"{x:.13g}" if isinstance(x, float) else str(x)

    def lst(xs):
        return "[" + ", ".join(num(x) for x in xs) + "]"

    lines = ['"""Reference outputs for test_step_regression.py, generated by running it as a',
             'script with the implementation before the performance rewrite."""',
             "# flake8: noqa", "REFERENCE = {"]
    for name, case in ref.items():
        lines.append(f"  {name!r}: {{'final': {lst(case['final'])}, 'steps': [")
        for row in case["steps"]:
            lines.append("    {" + ", ".join(f"{k!r}: {lst(v)}" for k, v in row.items()) + "},")
        lines.append("  ]},")
    lines.append("}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":        # print the reference module from the current implementation
    print(_format_reference({name: summarize(*run_case(name)) for name in CASES}), end="")
