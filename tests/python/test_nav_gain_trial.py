"""dp_nav's explicit gains (dp_nav.h) and tools/nav_gain_trial.py, which designs them, checked where they can be wrong.

- The stability check of an explicit-gain DOF (dp_nav_check: 20 squarings of each interval's loop matrix) is held
  to numpy's eigenvalues of the same linearised loop, over random gains around a Kalman design.
- The explicit path is the passive one when given the passive gains: the yaw axis's configured gains written as
  explicit keys give the same run to the bit (the gyro samples every period, so h = dt in both).
- The trial's Kalman yaw design reaches the estimator and sharpens the heading estimate by about the third the
  bound's model predicts; the position estimate, not given new gains, stays.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from holdfast_sil import metrics, sim
from holdfast_sil.link import load_core
from holdfast_sil.scenario import load_scenario
from nav_support import core_model, nav_check

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))
sys.path.insert(0, str(REPO / "tests" / "ref"))

import nav_bound as nb  # noqa: E402
import nav_gain_trial as trial  # noqa: E402
import nav_ref  # noqa: E402

SCN = "seagoing-hs25-est-pid"


@pytest.fixture(scope="module")
def world() -> dict:
    return nb.fit_world(SCN, None)


def loop_radius(cfg: dict, M: np.ndarray, D: np.ndarray, dt: float, i: int) -> float:
    """Largest spectral radius of DOF i's explicit-gain error loop over the intervals dp_nav_check covers (up to the
    kind's staleness), by numpy: A from nav_ref's exact wave transition, the kinetics' diagonal, h = dt."""
    Minv = np.linalg.inv(M)
    mh = 0.5 * (M[0, 0] + M[1, 1])
    mass = (mh, mh, M[2, 2])[i]
    w0, lam = cfg["omega0_rad_s"][i], cfg["lambda"][i]
    A = np.zeros((5, 5))
    A[:2, :2] = nav_ref.expm(np.array([[0.0, 1.0], [-w0 ** 2, -2.0 * lam * w0]]), dt)
    A[2, 2], A[2, 3] = 1.0, dt
    A[3, 3], A[3, 4] = 1.0 - dt * Minv[i, i] * D[i, i], dt * Minv[i, i]
    A[4, 4] = math.exp(-dt / cfg["T_b_s"][i])
    K = np.array([cfg["K11"][i], cfg["K12"][i], cfg["K2"][i], Minv[i, i] * mass * cfg["k4"][i],
                  mass * cfg["k3"][i]])
    C = np.array([0.0, 1.0, 1.0, 0.0, 0.0])
    n_max = min(64, math.ceil((cfg["stale_pos_s"] if i < 2 else cfg["stale_hdg_s"]) / dt - 1e-9))
    An, worst = np.eye(5), 0.0
    for _ in range(n_max):
        An = A @ An
        worst = max(worst, float(max(abs(np.linalg.eigvals(An @ (np.eye(5) - dt * np.outer(K, C)))))))
    return worst


@pytest.mark.parametrize("variant", ["double", "float"])
def test_the_explicit_stability_check_agrees_with_numpys_eigenvalues(variant: str) -> None:
    """Random yaw (and north) gains, log-uniform within a factor 10 of a Kalman design, signs kept: dp_nav_check
    accepts exactly the stable ones, away from a band of 0.2 % around a unit spectral radius. Both verdicts occur."""
    core = load_core(variant)
    lib = core.lib
    M, D, dt = nav_ref.M_PAPER, nav_ref.D_PAPER, 0.1
    m = core_model(core, M, D)
    rng = np.random.default_rng(7)
    seen = {True: 0, False: 0}
    for _ in range(300):
        i = int(rng.choice([0, 2]))
        cfg = {k: list(v) if isinstance(v, list) else v for k, v in nav_ref.DEFAULT.items()}
        for k, v in nav_ref.EXPLICIT_YAW.items():
            cfg[k] = list(v) if isinstance(v, list) else v
        for k in ("K11", "K12", "K2", "k3", "k4"):
            cfg[k][i] = nav_ref.EXPLICIT_YAW[k][2] * 10.0 ** rng.uniform(-1.0, 1.0)
        cfg["T_b_s"][i] = 10.0 ** rng.uniform(0.5, 3.0)
        cfg["explicit_gains"] = 1 << i
        rho = loop_radius(cfg, M, D, dt, i)
        if abs(rho - 1.0) < 2e-3:
            continue
        got = nav_check(core, cfg, m, dt)
        assert got == (lib.DP_OK if rho < 1.0 else lib.DP_ERR_INVAL), (i, rho, cfg)
        seen[rho < 1.0] += 1
    print(f"\n{variant}: {seen[True]} stable accepted, {seen[False]} unstable refused")
    assert seen[True] >= 30 and seen[False] >= 30


def test_the_passive_yaw_gains_written_as_explicit_give_the_same_run(world: dict) -> None:
    ref = nav_ref.Nav(cfg=world["nav"], M=world["M"], D=world["D"], dt=world["models"][0].dt)
    nav = world["nav"]
    over = {"config.nav.explicit_gains": 4, "config.nav.K11": [0.0, 0.0, float(ref.K11[2])],
            "config.nav.K12": [0.0, 0.0, float(ref.K12[2])], "config.nav.K2": [0.0, 0.0, float(ref.K2[2])],
            "config.nav.zeta_n": [nav["zeta_n"][0], nav["zeta_n"][1], 0.0]}  # unread for an explicit DOF
    sets = {"duration_s": 120.0}
    plain = sim.run(load_scenario(SCN, sets))
    again = sim.run(load_scenario(SCN, {**sets, **over}))
    assert np.array_equal(plain.eta, again.eta) and np.array_equal(plain.out["tau_c"], again.out["tau_c"])
    assert np.array_equal(plain.out["eta_hat"], again.out["eta_hat"])


def test_kalman_yaw_gains_reach_the_estimator_and_sharpen_the_heading(world: dict) -> None:
    """Seed 41, 250 s: the heading estimate's error p95 falls by about the third the bound's model predicts (over
    seeds 41-90: 0.204 -> 0.147 deg at T_a 20 s, docs/nav.md); the position estimate stays."""
    sets = {"duration_s": 250.0}
    base = metrics.at_sea_of(sim.run(load_scenario(SCN, sets)))["estimate_err_p95"]
    over = trial.overrides(world["nav"], trial.kalman_design(world, (2,), 20.0))
    k = metrics.at_sea_of(sim.run(load_scenario(SCN, {**sets, **over})))["estimate_err_p95"]
    print(f"\nestimate error p95: configured {base[0]:.3f} m {base[1]:.3f} deg, Kalman yaw {k[0]:.3f} m {k[1]:.3f} deg")
    assert k[1] < 0.8 * base[1]
    assert abs(k[0] - base[0]) < 0.15 * base[0]


def test_the_design_keys_invert_nav_bounds_gain_map(world: dict) -> None:
    """keys_of_gain of the configured yaw gains' per-measurement gain (nav_bound.passive_gain, h = dt at 10 Hz)
    gives back the configured K11, K12, K2, k3, k4."""
    m = world["models"][2]
    assert m.n_per == 1
    L = nb.passive_gain(world["nav"], 2, m.dt, m.n_per, world["M"], world["D"])
    keys = trial.keys_of_gain(L, m)
    ref = nav_ref.Nav(cfg=world["nav"], M=world["M"], D=world["D"], dt=m.dt)
    np.testing.assert_allclose([keys[k] for k in ("K11", "K12", "K2")], [ref.K11[2], ref.K12[2], ref.K2[2]],
                               rtol=1e-12)
    np.testing.assert_allclose([keys["k3"], keys["k4"]], [world["nav"]["k3"][2], world["nav"]["k4"][2]], rtol=1e-12)


@pytest.mark.parametrize("argv, msg", [
    (["--dofs", "3"], "--dofs"), (["--dofs", "22"], "--dofs"), (["--T-a", "-1"], "--T-a"),
    (["--T-a", "nan"], "--T-a"), (["--seeds", "50-41"], "empty"), (["--seeds", "x"], "expected"),
    (["--set", "seed"], "KEY=VALUE")])
def test_cli_refuses_bad_arguments(argv: list[str], msg: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        trial.main([SCN, *argv])
    assert exc.value.code == 2
    assert msg in capsys.readouterr().err


def test_the_kalman_scenario_carries_the_trials_design(world: dict) -> None:
    """seagoing-hs25-est-pid-kalman's [config.nav] yaw keys are the trial's design at T_a 20 s (to its 6 digits); the
    position axes keep the configured passive gains."""
    nav = load_scenario(SCN + "-kalman").ctrl_cfg["nav"]
    design = trial.kalman_design(world, (2,), 20.0)[2]
    assert nav["explicit_gains"] == 4
    for k in trial.KEYS:
        assert nav[k][2] == pytest.approx(design[k], rel=1e-5), k
        assert nav[k][:2] == world["nav"].get(k, [0.0, 0.0, 0.0])[:2], k


def test_the_kalman_scenario_holds_the_heading_closer_on_every_seed() -> None:
    """Seeds 41-45: the Kalman yaw gains give the lower heading p95 in every sea, and a median within the issue's
    0.5 deg (measured: median 0.358 against 0.485 deg, the worst 0.56 against 0.73; over seeds 41-240 medians of
    0.404-0.417 against 0.547-0.579 deg, docs/nav.md "Azimuths that line up"), with the heading estimate's error
    lower in every sea."""
    base, kal = [], []
    for s in range(41, 46):
        base.append(metrics.at_sea_of(sim.run(load_scenario(SCN, {"seed": s}))))
        kal.append(metrics.at_sea_of(sim.run(load_scenario(SCN + "-kalman", {"seed": s}))))
    for b, k in zip(base, kal, strict=True):
        assert k["heading_p95_deg"] < b["heading_p95_deg"]
        assert k["estimate_err_p95"][1] < b["estimate_err_p95"][1]
        assert k["footprint_p95_m"] < 1.2 * b["footprint_p95_m"]
    assert float(np.median([k["heading_p95_deg"] for k in kal])) < 0.5


def test_the_kalman_scenarios_whole_coupled_loop_is_stable() -> None:
    """dp_nav_check proves each explicit DOF on its own, with the diagonal of M^-1 and D. The shipped design must also
    hold with the axes coupled: nav_ref.loop_matrix, the full 15-state estimator linearised at psi = 0 (a heading
    sample every period, a position sample every n periods, the explicit DOF injected with h = dt), has a spectral
    radius below 1 for every position interval up to stale_pos_s (measured: at most 0.9961, at n = 1); and the
    firmware's check accepts the configuration."""
    scn = load_scenario(SCN + "-kalman")
    nav = scn.ctrl_cfg["nav"]
    M, D = np.asarray(scn.ctrl_cfg["model"]["M"], float), np.asarray(scn.ctrl_cfg["model"]["D"], float)
    n_stale = int(round(nav["stale_pos_s"] / scn.dt_s))
    rho = [max(abs(np.linalg.eigvals(nav_ref.loop_matrix(nav, M, D, scn.dt_s, n)))) for n in range(1, n_stale + 1)]
    assert max(rho) < 0.999, max(rho)
    sim.run(load_scenario(SCN + "-kalman", {"duration_s": 1.0}))  # dp_ctrl_init refuses a configuration it rejects
