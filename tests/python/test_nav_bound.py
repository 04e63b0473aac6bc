"""tools/nav_bound.py: the at-sea bound's linear model checked against the SIL and against itself.

The bound is only as good as its model, so the model is tested where it can be wrong. It must predict the SIL's
own estimate error, through the estimator as shipped. Its covariance algebra must agree with a simulation of the
same estimator. The Kalman gain must be no worse than any other gain tried. And every frontier point measured on
the sensors must lie above the same controller on the exact state.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from holdfast_sil import sim
from holdfast_sil.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

import nav_bound as nb  # noqa: E402


@pytest.fixture(scope="module")
def world() -> dict:
    return nb.fit_world("seagoing-hs25-est", None)


def test_the_model_predicts_the_sils_estimate_error(world: dict) -> None:
    """The estimator as shipped, run in the SIL with realistic sensors: its LF estimate error std (north position,
    surge velocity, heading, yaw rate) against the model's prediction for the same passive gains. The GNSS bias,
    which the model leaves out of the estimate error, moves the position; the velocity and the heading do not
    see it. Measured: 0.0492 against 0.0456 m/s, 0.111 against 0.119 deg, 0.0362 against 0.0373 deg/s."""
    scn = load_scenario("seagoing-hs25-est")
    res = sim.run(scn)
    w = res.t >= scn.metrics_from_s - 1e-9
    e_nu = res.out["nu_hat"][w] - res.nu[w]
    e_psi = np.angle(np.exp(1j * (res.out["eta_hat"][w, 2] - res.eta[w, 2])))
    got = {"nu": float(np.std(e_nu[:, 0])), "psi": float(np.std(e_psi)), "r": float(np.std(e_nu[:, 2]))}
    pred = {}
    for i, (k_eta, k_nu) in ((0, ("-", "nu")), (2, ("psi", "r"))):
        m = world["models"][i]
        F, _, Q = nb.discrete(m, with_thrust=False)
        P = nb.estimator_error(m, F, Q, nb.passive_gain(world["nav"], i, m.dt, m.n_per, world["M"], world["D"]))
        assert P is not None
        if k_eta != "-":
            pred[k_eta] = math.sqrt(P[nb.ETA, nb.ETA])
        pred[k_nu] = math.sqrt(P[nb.NU, nb.NU])
    for k in got:
        assert got[k] == pytest.approx(pred[k], rel=0.15), (k, got[k], pred[k])


def test_the_model_is_driven_to_the_runs_wave_motion_and_load(world: dict) -> None:
    """The discrete model's stationary covariance: the wave motion xi2 and the load have the std fitted to the
    run, in every DOF."""
    for m in world["models"]:
        F, _, Q = nb.discrete(m, with_thrust=False)
        idx = [nb.XI1, nb.XI2, nb.ACC]           # the stationary part (eta and nu integrate and have no stationary std)
        P = scipy.linalg.solve_discrete_lyapunov(F[np.ix_(idx, idx)], Q[np.ix_(idx, idx)])
        assert math.sqrt(P[1, 1]) == pytest.approx(m.sigma_wf, rel=1e-6)
        assert math.sqrt(P[2, 2]) == pytest.approx(m.sigma_a, rel=1e-6)


def test_covariance_matches_a_simulation_of_the_same_estimator(world: dict) -> None:
    """estimator_error (lifted Lyapunov equation) against 60,000 periods of the linear model and the passive
    estimator simulated, within the sampling error."""
    m = world["models"][0]
    F, _, Q = nb.discrete(m, with_thrust=False)
    L = nb.passive_gain(world["nav"], 0, m.dt, m.n_per, world["M"], world["D"])
    P = nb.estimator_error(m, F, Q, L)
    assert P is not None
    rng = np.random.default_rng(3)
    Lq = np.linalg.cholesky(Q + 1e-30 * np.eye(5))
    C = nb.measurement(5)[0]
    e = np.zeros(5)               # estimation error x - x^ (the input cancels)
    n = 60000
    w = rng.standard_normal((n, 5)) @ Lq.T
    v = m.sigma_r * rng.standard_normal(n)
    hist = np.empty((n, 2))
    for k in range(n):
        if k % m.n_per == 0:
            e = e - L * (C @ e + v[k])
        hist[k] = e[nb.ETA], e[nb.NU]
        e = F @ e + w[k]
    sim_std = hist[2000:].std(axis=0)
    assert sim_std[0] == pytest.approx(math.sqrt(P[nb.ETA, nb.ETA]), rel=0.08)
    assert sim_std[1] == pytest.approx(math.sqrt(P[nb.NU, nb.NU]), rel=0.08)


def test_the_kalman_gain_is_no_worse_than_the_passive_one_or_a_perturbed_one(world: dict) -> None:
    for i in (0, 2):
        m = world["models"][i]
        F, _, Q = nb.discrete(m, with_thrust=False)
        Lk = nb.kalman_gain(m, F, Q)
        Pk = nb.estimator_error(m, F, Q, Lk)
        assert Pk is not None
        others = [nb.passive_gain(world["nav"], i, m.dt, m.n_per, world["M"], world["D"])]
        others += [Lk * (1.0 + 0.2 * np.eye(5)[j]) for j in range(5)]
        for L in others:
            P = nb.estimator_error(m, F, Q, L)
            if P is None:
                continue
            # the Kalman filter minimises the posterior error at each measurement, so the trace of its
            # period-averaged covariance over the LF states is at most that of any other gain's
            assert np.trace(Pk[2:, 2:]) <= np.trace(P[2:, 2:]) * (1.0 + 1e-9)


def test_every_frontier_point_on_the_sensors_lies_above_the_exact_state(world: dict) -> None:
    for rho in (1e2, 1e3):
        a = nb.frontier_point(world["models"][:2], rho, 8000, 1, False, world["mass"][0])
        b = nb.frontier_point(world["models"][:2], rho, 8000, 1, True, world["mass"][0])
        assert b["p95"] < a["p95"]
        assert all(math.isfinite(x) for x in (*a.values(), *b.values()))


def test_cli_refuses_ideal_sensors_and_a_malformed_set(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        nb.main(["seagoing-hs25-est", "--set", "sensors.ideal=true", "--steps", "100"])
    assert exc.value.code == 2
    assert "ideal sensors" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        nb.main(["seagoing-hs25-est", "--set", "no-equals-sign"])
    assert exc.value.code == 2
