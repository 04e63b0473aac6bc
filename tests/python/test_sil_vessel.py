"""Vessel physics (eq. 1): free decay under D, steady drift under a constant load, RK4 convergence order.

References are independent: scipy's matrix exponential for the linear velocity dynamics and scipy's DOP853 at
tight tolerance for the full nonlinear model.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from holdfast_sil import config
from holdfast_sil.vessel import Vessel
from scipy.integrate import solve_ivp
from scipy.linalg import expm

CFG = config.load()
M = np.array(CFG["model"]["M"])
D = np.array(CFG["model"]["D"])


def reference(eta0, nu0, t_end, load=None):
    Minv = np.linalg.inv(M)

    def f(t, s):
        psi = s[2]
        nu = s[3:]
        J = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
        tau = np.zeros(3) if load is None else np.asarray(load(t, psi, *nu))
        return np.concatenate([J @ nu, Minv @ (tau - D @ nu)])

    sol = solve_ivp(f, (0, t_end), np.concatenate([eta0, nu0]), method="DOP853", rtol=1e-12, atol=1e-12)
    return sol.y[:, -1]


def integrate(eta0, nu0, t_end, h, load=None):
    v = Vessel(M, D, eta0, nu0)
    n = round(t_end / h)
    for _ in range(n):
        if load is None:
            v.step(h, (0.0, 0.0, 0.0))
        else:
            v.step(h, (0.0, 0.0, 0.0), load)
    return np.concatenate([v.eta, v.nu]), v


def test_free_decay_matches_matrix_exponential():
    nu0 = np.array([0.8, -0.4, math.radians(0.5)])
    s, _ = integrate([0, 0, 0], nu0, 120.0, 0.02)
    # nu(t) = expm(-M^-1 D t) nu0: the velocity equation of eq. (1) is linear and independent of eta
    nu_ref = expm(-np.linalg.solve(M, D) * 120.0) @ nu0
    np.testing.assert_allclose(s[3:], nu_ref, rtol=1e-9, atol=1e-12)


def test_free_decay_pose_matches_dop853_and_decays():
    eta0 = [3.0, -2.0, 0.3]
    nu0 = [0.5, 0.2, 0.01]
    s, _ = integrate(eta0, nu0, 200.0, 0.02)
    ref = reference(eta0, nu0, 200.0)
    np.testing.assert_allclose(s, ref, rtol=1e-8, atol=1e-8)
    # surge decays as exp(-D11/M11 t)
    assert s[3] == pytest.approx(nu0[0] * math.exp(-D[0, 0] / M[0, 0] * 200.0), rel=1e-9)


def test_paper_damping_has_one_slow_unstable_sway_yaw_mode():
    # The paper's D couples sway and yaw with D23 D32 > D22 D33: -M^-1 D has one positive eigenvalue, a slow
    # straight-line instability (time constant about 57 min, docs/deviations.md D-SHIP-3). The model keeps it.
    ev = np.sort(np.linalg.eigvals(-np.linalg.solve(M, D)).real)
    assert ev[0] < 0 and ev[1] < 0 and 0 < ev[2] < 1.0 / 3000.0
    # the simulated hull shows exactly that growth rate: a sway-yaw perturbation grows as exp(ev t)
    w, V = np.linalg.eig(-np.linalg.solve(M, D))
    k = int(np.argmax(w.real))
    nu0 = np.real(V[:, k]) * 0.01
    s, _ = integrate([0, 0, 0], nu0, 600.0, 0.05)
    np.testing.assert_allclose(s[3:], nu0 * math.exp(w[k].real * 600.0), rtol=1e-8, atol=1e-14)


def test_steady_drift_under_constant_body_load():
    # surge is decoupled and stable: a constant surge load gives u -> X / D11 from rest
    v = Vessel(M, D, [0, 0, 0.4], [0, 0, 0])
    h = 0.05
    for _ in range(int(40000 / h) // 10):
        v.step(10 * h, (1.0e3, 0.0, 0.0))
    assert v.nu[0] == pytest.approx(1.0e3 / D[0, 0], rel=1e-6)
    # a load in every axis: nu_ss = D^-1 tau is the equilibrium (sway-yaw is unstable, so start on it)
    nu_ss = np.array([0.2, -0.1, 0.0])
    tau = D @ nu_ss
    v = Vessel(M, D, [0, 0, 0.4], nu_ss)
    for _ in range(int(600 / h)):
        v.step(h, tau)
    np.testing.assert_allclose(v.nu, nu_ss, atol=1e-9)
    # drift velocity in the earth frame is J(psi) nu_ss with psi fixed
    psi = v.eta[2]
    assert psi == pytest.approx(0.4, abs=1e-4)
    x0, y0 = v.eta[0], v.eta[1]
    for _ in range(int(100 / h)):
        v.step(h, tau)
    vx = (v.eta[0] - x0) / 100.0
    vy = (v.eta[1] - y0) / 100.0
    assert vx == pytest.approx(math.cos(psi) * 0.2 + math.sin(psi) * 0.1, rel=1e-4)
    assert vy == pytest.approx(math.sin(psi) * 0.2 - math.cos(psi) * 0.1, rel=1e-4)


def test_rk4_converges_at_fourth_order_with_time_varying_load():
    def load(t, psi, u, v, r):
        return (5e4 * math.sin(0.3 * t), 3e4 * math.cos(0.2 * t), 2e6 * math.sin(0.1 * t + psi))

    eta0, nu0, T = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 60.0
    ref = reference(eta0, nu0, T, load)
    errs = []
    for h in (0.4, 0.2, 0.1):
        s, _ = integrate(eta0, nu0, T, h, load)
        errs.append(np.abs(s - ref).max())
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(3.5 < o < 4.5 for o in orders), (errs, orders)


def test_rejects_bad_matrices():
    with pytest.raises(ValueError):
        Vessel(-M, D)
    bad = D.copy()
    bad[0, 0] = float("nan")
    with pytest.raises(ValueError):
        Vessel(M, bad)
