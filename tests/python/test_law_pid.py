"""The DP PID law kind (DP_LAW_PID, D-LAW-6; docs/equations.md "DP PID"): the C law against a numpy reference of
the same equations in both arithmetic variants, its anti-windup, the refusal of bad gains, and a SIL run that
holds station without a disturbance observer where the paper's law without its observer does not."""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np
from holdfast_sil import metrics, sim
from holdfast_sil.scenario import load_scenario

M = np.diag([1.610242e6, 2.18685e6, 4.2522e8])
D = np.array([[6.59397e2, 0.0, 0.0], [0.0, 1.018375e3, 3.501e4], [0.0, 2.187e4, 3.3566e5]])


def rot(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def pid_ref(g: dict[str, np.ndarray], eta, nu, eta_d, eta_d_dot, b_hat, z):
    """tau_c = -R^T (Kp e + Ki z) - Kd (nu - R^T eta_d_dot) - g_ff R^T b_hat (no clamp active)."""
    e = np.array(eta) - np.array(eta_d)
    e[2] = wrap(e[2])
    Rt = rot(eta[2]).T
    tau = -Rt @ (g["Kp"] * e + g["Ki"] * np.array(z)) - g["Kd"] * (np.array(nu) - Rt @ np.array(eta_d_dot))
    return tau - g["ff"] * (Rt @ np.array(b_hat)), e


def make(core: ModuleType, g: dict[str, np.ndarray], int_max=(50.0, 50.0, 5.0)):
    ffi, lib = core.ffi, core.lib
    m = ffi.new("dp_model_t *")
    for i in range(3):
        for j in range(3):
            m.M[i][j] = float(M[i, j])
            m.D[i][j] = float(D[i, j])
    assert lib.dp_model_init(m) == lib.DP_OK
    c = ffi.new("dp_law_cfg_t *")
    c.kind = lib.DP_LAW_PID
    c.K1 = [0.055, 0.045, 0.035]
    c.eps1 = [0.01] * 3
    c.r1 = 0.6
    setattr(c, "lambda", [0.05] * 3)  # a Python keyword: cffi keeps the C name
    c.rho = 0.8
    c.K2 = [0.031, 0.023, 0.035]
    c.eps2 = [0.03, 0.03, 0.012]
    c.r2 = 0.6
    c.phidot_mode = lib.DP_PHIDOT_REGULARISED
    c.phidot_delta = [0.05, 0.05, 0.001]
    c.theta_mode = lib.DP_THETA_REGULARISED
    c.theta_delta = [0.01, 0.01, 0.001]
    c.nitsm_k4 = [1.0] * 3
    c.tau_max = [1.0e7, 1.0e7, 1.0e9]
    c.int_max = list(int_max)
    c.pid_Kp = [float(v) for v in g["Kp"]]
    c.pid_Ki = [float(v) for v in g["Ki"]]
    c.pid_Kd = [float(v) for v in g["Kd"]]
    c.pid_ff = float(g["ff"])
    law = ffi.new("dp_law_t *")
    assert lib.dp_law_init(law, c, m) == lib.DP_OK
    return law, c, m


GAINS = {"Kp": np.array([1.61e4, 2.19e4, 4.25e6]), "Ki": np.array([1.61e2, 2.19e2, 4.25e4]),
         "Kd": np.array([3.21e5, 4.36e5, 8.47e7]), "ff": 0.7}


def test_pid_matches_the_numpy_reference_and_integrates_with_its_hold_mask(core: ModuleType) -> None:
    ffi, lib = core.ffi, core.lib
    law, _, _ = make(core, GAINS)
    rng = np.random.default_rng(9)
    rtol = 1e-12 if ffi.sizeof("dp_real_t") == 8 else 2e-6
    z = np.zeros(3)
    dt = 0.1
    for k in range(200):
        eta = [rng.normal(10, 2), rng.normal(-5, 2), rng.uniform(-3.1, 3.1)]
        nu = list(rng.normal(0, [0.3, 0.3, 0.01]))
        eta_d = [rng.normal(7, 2), rng.normal(-5, 2), rng.uniform(-3.1, 3.1)]  # heading errors wrap; z_x winds up
        eta_d_dot = list(rng.normal(0, [0.2, 0.2, 0.005])) if k % 2 else [0.0, 0.0, 0.0]
        b_hat = list(rng.normal(0, [2e4, 2e4, 1e6]))
        lin = ffi.new("dp_law_in_t *")
        lin.eta, lin.nu, lin.eta_d, lin.eta_d_dot, lin.b_hat = eta, nu, eta_d, eta_d_dot, b_hat
        lin.dt_s = dt
        sig = ffi.new("dp_law_signals_t *")
        lib.dp_law_compute(law, lin, sig)
        want, e = pid_ref(GAINS, eta, nu, eta_d, eta_d_dot, b_hat, z)
        scale = np.abs(GAINS["Kp"] * np.abs(e)) + GAINS["Kd"] * 0.5 + np.abs(b_hat) + 1.0
        assert np.all(np.abs(np.array(list(sig.tau_c)) - want) <= rtol * (np.abs(want) + scale)), k
        assert np.allclose(list(sig.e_eta), e, rtol=0, atol=1e-5)
        assert list(sig.s_v) == list(law.pid_z)  # the integral is reported in s_v
        assert sig.int_hold == 0
        # anti-windup mask (conditional integration): hold i where (R(psi) r)_i e_i < 0
        r = rng.normal(0, [1e4, 1e4, 1e6], size=3)
        r_e = rot(eta[2]) @ r
        want_mask = sum(1 << i for i in range(3) if r_e[i] * e[i] < 0)
        mask = lib.dp_law_pid_hold(sig, eta[2], list(r))
        assert mask == want_mask
        sig.int_hold = mask if k % 3 == 0 else 0
        assert lib.dp_law_update(law, sig, dt) == lib.DP_OK
        for i in range(3):
            if not (sig.int_hold >> i) & 1:
                z[i] = min(max(z[i] + dt * e[i], -law.cfg.int_max[i]), law.cfg.int_max[i])
        assert np.allclose(list(law.pid_z), z, rtol=1e-5, atol=1e-4)
    assert law.n_int_clamped > 0  # the clamp (|z_i| <= int_max_i) was reached and counted
    assert np.all(np.abs(list(law.pid_z)) <= np.array(list(law.cfg.int_max)))
    lib.dp_law_reset(law)
    assert list(law.pid_z) == [0.0, 0.0, 0.0]


def test_pid_feed_forward_cancels_the_estimators_bias(core: ModuleType) -> None:
    """dp_nav: M nu_dot = -D nu + R^T b + tau; on station at rest, tau_c = -g_ff R^T b_hat exactly."""
    ffi, lib = core.ffi, core.lib
    law, _, _ = make(core, {**GAINS, "ff": 1.0})
    lin = ffi.new("dp_law_in_t *")
    lin.eta = lin.eta_d = [3.0, 4.0, 0.7]
    lin.b_hat = [2.0e4, -1.0e4, 3.0e5]
    lin.dt_s = 0.1
    sig = ffi.new("dp_law_signals_t *")
    lib.dp_law_compute(law, lin, sig)
    b_body = rot(0.7).T @ np.array([2.0e4, -1.0e4, 3.0e5])
    assert np.allclose(list(sig.tau_c), -b_body, rtol=1e-6)
    assert np.allclose(np.array(list(sig.tau_c)) + b_body, 0.0, atol=1e-2)  # the bias is cancelled


def test_pid_gains_out_of_range_are_refused_and_the_state_is_untouched(core: ModuleType) -> None:
    ffi, lib = core.ffi, core.lib
    law, c, m = make(core, GAINS)
    law.pid_z = [1.0, 2.0, 0.5]
    for field, i, bad, st in (("pid_Kp", 0, float("nan"), lib.DP_ERR_NANINF), ("pid_Ki", 1, -1.0, lib.DP_ERR_INVAL),
                              ("pid_Kd", 2, 2e12, lib.DP_ERR_INVAL), ("pid_Kd", 1, float("inf"), lib.DP_ERR_NANINF),
                              ("pid_ff", None, 1.5, lib.DP_ERR_INVAL), ("pid_ff", None, -0.1, lib.DP_ERR_INVAL),
                              ("pid_ff", None, float("nan"), lib.DP_ERR_NANINF)):
        bad_c = ffi.new("dp_law_cfg_t *", c[0])
        if i is None:
            setattr(bad_c, field, bad)
        else:
            getattr(bad_c, field)[i] = bad
        assert lib.dp_law_check_cfg(bad_c) == st, (field, bad)
        assert lib.dp_law_retune(law, bad_c) == st
        assert list(law.pid_z) == [1.0, 2.0, 0.5] and law.cfg.pid_ff == c.pid_ff
        if st == lib.DP_ERR_INVAL:
            bad_c.kind = lib.DP_LAW_FTC  # range-checked only for kind PID; finite always
            assert lib.dp_law_check_cfg(bad_c) == lib.DP_OK
    # kind is cold: a running PID does not become the paper's law by retune
    ftc = ffi.new("dp_law_cfg_t *", c[0])
    ftc.kind = lib.DP_LAW_FTC
    assert lib.dp_law_retune(law, ftc) == lib.DP_ERR_COLD
    # a lowered clamp applies at once
    lower = ffi.new("dp_law_cfg_t *", c[0])
    lower.int_max = [0.5, 0.5, 0.5]
    assert lib.dp_law_retune(law, lower) == lib.DP_OK
    assert list(law.pid_z) == [0.5, 0.5, 0.5]


def test_pid_holds_station_without_a_disturbance_observer_where_the_papers_law_does_not() -> None:
    """Case 2's sea, true LF state fed (sensors.ideal), observer NONE: the PID (w_n 0.2 rad/s) keeps the 95 %
    footprint under 0.45 m; the paper's law without its ADO gives 0.67 m (docs/nav.md), so the bound can fail."""
    w = 0.2
    Md, Dd = np.diag(M), np.diag(D)
    sets = {"sensors.ideal": True, "config.obs.kind": "NONE", "config.ads.enable": 0, "config.law.kind": "PID",
            "config.law.pid_Kp": list(Md * w * w), "config.law.pid_Kd": list(2.0 * Md * w - Dd),
            "config.law.pid_Ki": list(Md * w ** 3 / 10.0)}
    a = metrics.from_result(sim.run(load_scenario("seagoing-hs25-raw", sets)))["at_sea"]
    assert a["footprint_p95_m"] < 0.45, a["footprint_p95_m"]
    assert a["heading_p95_deg"] < 0.5, a["heading_p95_deg"]
    paper = sim.run(load_scenario("seagoing-hs25-raw", {k: v for k, v in sets.items() if "law" not in k}))
    assert metrics.from_result(paper)["at_sea"]["footprint_p95_m"] > 0.45  # the bound separates the two laws


def test_pid_through_the_estimator_holds_the_heading_closer_than_the_papers_law() -> None:
    """The shipped seagoing-hs25-est-pid (realistic sensors, the wave filter, the PID's default gains) against the
    paper's law in seagoing-hs25-est, seeds 41-45, both with the scenarios' azimuth pull (D-SEA-6). Both hold the
    heading within 1.5 deg on every seed; the PID holds it closer as a median (measured 0.485 against 0.675 deg;
    0.40-0.73 against 0.51-0.72 deg, closer in 3 of the 5; over seeds 41-140 medians of 0.555 and 0.632 deg,
    docs/nav.md "Azimuths that line up"). The position goal of 0.5 m is met by neither (docs/nav.md "The at-sea
    bound": no controller can on these sensors), so only a loose position bound is asserted."""
    seeds = range(41, 46)
    pid = [metrics.from_result(sim.run(load_scenario("seagoing-hs25-est-pid", {"seed": s})))["at_sea"]
           for s in seeds]
    ftc = [metrics.from_result(sim.run(load_scenario("seagoing-hs25-est", {"seed": s})))["at_sea"] for s in seeds]
    for s, p, f in zip(seeds, pid, ftc, strict=True):
        assert p["heading_p95_deg"] < 1.5 and f["heading_p95_deg"] < 1.5, (s, p["heading_p95_deg"],
                                                                           f["heading_p95_deg"])
        assert p["footprint_p95_m"] < 3.0, (s, p["footprint_p95_m"])
    med_pid = float(np.median([p["heading_p95_deg"] for p in pid]))
    med_ftc = float(np.median([f["heading_p95_deg"] for f in ftc]))
    assert med_pid < 0.9 * med_ftc, (med_pid, med_ftc)
