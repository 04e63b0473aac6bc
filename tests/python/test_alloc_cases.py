"""dp_alloc_init / dp_alloc_solve behaviour on the reference ship (config/holdfast.toml), through cffi.
Support (configuration, cases, QP readback, limits): alloc_support.py."""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any

import numpy as np
import pytest
from alloc_support import (
    DP_ERR_INVAL,
    DP_ERR_NANINF,
    DP_OK,
    FLAG_CAP,
    FLAG_NO_THR,
    ITER_MAX,
    N_THR_MAX,
    dtype_of,
    fill_cfg,
    new_alloc,
    read_qp,
    reference_cfg,
    solve,
    state_arrays,
)
from holdfast_sil.angles import wrap_pi

# ---- API tests ------------------------------------------------------------------------------------------------------


def test_reference_init_and_qp_shape(core: ModuleType) -> None:
    d = reference_cfg()
    a, st = new_alloc(core, d)
    assert st == DP_OK
    assert core.lib.dp_alloc_build_qp(a, core.ffi.new("dp_real_t[3]", [1e4, -2e4, 3e5]), 0xF) == DP_OK
    qp = read_qp(a)
    assert a.qp.box.n == 8
    np.testing.assert_allclose(qp.H, qp.H.T, rtol=0, atol=0)
    assert np.all(np.linalg.eigvalsh(qp.H) > 0)
    # H, g, c0 from A, W, Q, U as the header states (numpy, independent of the C products)
    Wd = np.diag(d["W"])
    D = np.diag(list(d["Q"]) + list(d["U"]))
    rtol = 1e-12 if dtype_of(core) is np.float64 else 1e-5
    np.testing.assert_allclose(qp.H, 2 * (D + qp.A.T @ Wd @ qp.A), rtol=rtol, atol=rtol * np.abs(qp.H).max())
    np.testing.assert_allclose(qp.g, -2 * qp.A.T @ Wd @ qp.tau_s, rtol=rtol, atol=rtol * np.abs(qp.g).max())
    assert qp.c0 == pytest.approx(qp.tau_s @ Wd @ qp.tau_s, rel=rtol)
    np.testing.assert_allclose(qp.tau_s, [1e4 / 65e3, -2e4 / 65e3, 3e5 / (65e3 * 23.0)], rtol=rtol)


def test_init_rejects_each_bad_field(core_d: ModuleType) -> None:
    d = reference_cfg()
    bad: list[tuple[str, Any, int]] = [
        ("n_thr", 0, DP_ERR_INVAL), ("n_thr", N_THR_MAX + 1, DP_ERR_INVAL), ("dt_s", 0.0, DP_ERR_INVAL),
        ("dt_s", 10.5, DP_ERR_INVAL), ("dt_s", math.nan, DP_ERR_NANINF), ("f_ref_N", 0.0, DP_ERR_INVAL),
        ("l_ref_m", -1.0, DP_ERR_INVAL), ("max_iter", 0, DP_ERR_INVAL), ("max_iter", ITER_MAX + 1, DP_ERR_INVAL),
        ("f_turn_N", -1.0, DP_ERR_INVAL), ("f_turn_N", 65e3, DP_ERR_INVAL), ("f_turn_N", math.inf, DP_ERR_NANINF),
        ("Q", [0.0, 1, 1, 1], DP_ERR_INVAL), ("U", [1, 1, 1, 2e6], DP_ERR_INVAL), ("W", [1e3, 0.0, 1e3], DP_ERR_INVAL),
        ("W", [1e3, 2e9, 1e3], DP_ERR_INVAL), ("Q", [math.nan, 1, 1, 1], DP_ERR_NANINF),
        # D-ALLOC-9 fields
        ("f_bias_N", -1.0, DP_ERR_INVAL), ("f_bias_N", 66e3, DP_ERR_INVAL), ("f_bias_N", math.nan, DP_ERR_NANINF),
        ("U_bias", -1.0, DP_ERR_INVAL), ("U_bias", 2e6, DP_ERR_INVAL), ("Q_pow", -0.5, DP_ERR_INVAL),
        ("Q_pow", math.inf, DP_ERR_NANINF), ("T_hold_s", -1.0, DP_ERR_INVAL), ("T_hold_s", 0.05, DP_ERR_INVAL),
        ("T_hold_s", 2e4, DP_ERR_INVAL), ("alpha_bias_rad", [0.0, 4.0, 0.0, 0.0], DP_ERR_INVAL),
        ("alpha_bias_rad", [0.0, math.nan, 0.0, 0.0], DP_ERR_NANINF),
    ]
    for key, val, want in bad:
        e = dict(d)
        e[key] = val
        a, st = new_alloc(core_d, e)
        assert st == want, (key, val, st)
        assert a.cfg.n_thr == 0, "a rejected init must not write the state"
    thr_bad: list[tuple[str, Any, int]] = [
        ("f_min_N", -1.0, DP_ERR_INVAL), ("f_max_N", 0.0, DP_ERR_INVAL), ("f_max_N", 2e7, DP_ERR_INVAL),
        ("df_up_N_s", 0.0, DP_ERR_INVAL), ("df_dn_N_s", -5.0, DP_ERR_INVAL), ("dalpha_max_rad_s", 0.0, DP_ERR_INVAL),
        ("x_m", 1e4, DP_ERR_INVAL), ("y_m", math.nan, DP_ERR_NANINF),
        ("sectors", [{"lo_rad": 0.0, "hi_rad": 0.0}], DP_ERR_INVAL),
        ("sectors", [{"lo_rad": 4.0, "hi_rad": 1.0}], DP_ERR_INVAL),
        ("sectors", [{"lo_rad": 0.0, "hi_rad": math.inf}], DP_ERR_NANINF),
        ("sectors", [{"lo_rad": 0.0, "hi_rad": 1.0}, {"lo_rad": 0.5, "hi_rad": 2.0}], DP_ERR_INVAL),
        ("sectors", [{"lo_rad": 3.0, "hi_rad": -3.0}, {"lo_rad": -3.1, "hi_rad": -2.0}], DP_ERR_INVAL),
        ("kind", 3, DP_ERR_INVAL), ("alpha_fixed_rad", math.nan, DP_ERR_NANINF),
    ]
    for key, val, want in thr_bad:
        e = dict(d)
        e["thr"] = [dict(t) for t in d["thr"]]
        e["thr"][2][key] = val
        _, st = new_alloc(core_d, e)
        assert st == want, (key, val, st)
    # the bias schedule is checked only when a bias is configured
    for on, off, want in ((0.5, 0.5, DP_ERR_INVAL), (-0.1, 0.5, DP_ERR_INVAL), (0.2, 11.0, DP_ERR_INVAL),
                          (0.2, 0.4, DP_OK)):
        e = dict(d, U_bias=10.0, bias_util_on=on, bias_util_off=off)
        assert new_alloc(core_d, e)[1] == want, (on, off)
        assert new_alloc(core_d, dict(e, U_bias=0.0, f_bias_N=0.0))[1] == DP_OK
    # kinds (D-ALLOC-10): reverse thrust only for reversible and tunnel thrusters; a tunnel has no sectors and a
    # fixed direction in [-pi, pi]
    for over, want in (({"f_min_N": -1.0}, DP_ERR_INVAL), ({"kind": "AZIMUTH_REV", "f_min_N": -30e3}, DP_OK),
                       ({"kind": "AZIMUTH_REV", "f_min_N": 1e3}, DP_ERR_INVAL),
                       ({"kind": "AZIMUTH_REV", "f_min_N": -2e7}, DP_ERR_INVAL),
                       ({"kind": "TUNNEL", "f_min_N": -30e3, "alpha_fixed_rad": 1.5, "dalpha_max_rad_s": 0.0}, DP_OK),
                       ({"kind": "TUNNEL", "f_min_N": -30e3, "alpha_fixed_rad": 4.0}, DP_ERR_INVAL),
                       ({"kind": "TUNNEL", "f_min_N": -30e3, "sectors": [{"lo_rad": 0.0, "hi_rad": 1.0}]},
                        DP_ERR_INVAL),
                       ({"kind": "AZIMUTH_REV", "f_min_N": -30e3, "dalpha_max_rad_s": 0.0}, DP_ERR_INVAL)):
        e = dict(d)
        e["thr"] = [dict(t) for t in d["thr"]]
        e["thr"][1].update(over)
        assert new_alloc(core_d, e)[1] == want, over
    # conditioning guard: weights whose Hessian the float Cholesky could not factor
    e = dict(d)
    e["Q"] = [1e-6] * 4
    e["W"] = [1e9] * 3
    assert new_alloc(core_d, e)[1] == DP_ERR_INVAL
    # seeds: non-finite rejected, out of range clamped and wrapped
    assert new_alloc(core_d, d, [0, math.nan, 0, 0])[1] == DP_ERR_NANINF
    a, st = new_alloc(core_d, d, [-5.0, 1e6, 3e4, 0.0], [7.0, -4.0, 0.5, math.pi])
    assert st == DP_OK
    f0, a0 = state_arrays(core_d, a)
    np.testing.assert_array_equal(f0, [0.0, 65e3, 3e4, 0.0])
    np.testing.assert_allclose(wrap_pi(a0 - np.array([7.0, -4.0, 0.5, math.pi])), 0.0, atol=1e-15)
    assert np.all((a0 >= -math.pi - 1e-15) & (a0 < math.pi))


def test_unavailable_thruster_gets_zero_at_once(core: ModuleType) -> None:
    d = reference_cfg()
    a, _ = new_alloc(core, d, [40e3] * 4, [0.3, -0.2, 1.0, 2.0])
    s = solve(core, a, [5e4, 2e4, 1e5], 0b1011)
    assert s.status == DP_OK and (s.flags & FLAG_NO_THR) == 0
    assert s.f[2] == 0.0 and s.alpha[2] == dtype_of(core)(1.0)
    assert all(x > 0 for x in s.f[[0, 1, 3]])
    # bits above n_thr are ignored; no thruster at all: DP_OK flagged NO_THR, all stop, azimuths hold
    _, al_before = state_arrays(core, a)
    s = solve(core, a, [5e4, 2e4, 1e5], 0xF0)
    assert s.status == DP_OK and s.flags == FLAG_NO_THR
    np.testing.assert_array_equal(s.f, 0.0)
    np.testing.assert_array_equal(s.alpha, al_before)


def test_nan_demand_rejected_state_kept(core: ModuleType) -> None:
    ffi = core.ffi
    d = reference_cfg()
    a, _ = new_alloc(core, d, [30e3, 2e3, 65e3, 500.0], [0.1, 0.2, 0.3, 0.4])
    solve(core, a, [4e4, 1e4, 2e5], 0xF)
    before = bytes(ffi.buffer(a))
    f0, al0 = state_arrays(core, a)
    n_calls, n_rej = a.n_calls, a.n_rejected
    for bad in ([math.nan, 0, 0], [0, math.inf, 0], [0, 0, -math.inf]):
        s = solve(core, a, bad, 0b0111)
        assert s.status == DP_ERR_NANINF
        dt = dtype_of(core)
        h = dt(d["dt_s"])
        want = np.array([max(dt(0.0), dt(f0[i] - dt(dt(10e3) * h))) for i in range(3)] + [0.0], dtype=dt)
        np.testing.assert_array_equal(s.f, want)  # ramped down at the fall rate; thruster 3 unavailable: 0
        np.testing.assert_array_equal(s.alpha, al0)
        f0 = s.f
    assert a.n_rejected == n_rej + 3 and a.n_calls == n_calls
    # everything except f_prev (the emitted command) and the rejection counter is byte-identical
    after = bytes(ffi.buffer(a))
    off_f = ffi.offsetof("dp_alloc_t", "f_prev_N")
    off_r = ffi.offsetof("dp_alloc_t", "n_rejected")
    sz_f = ffi.sizeof("dp_real_t") * N_THR_MAX
    mask = [not (off_f <= k < off_f + sz_f or off_r <= k < off_r + 4) for k in range(len(before))]
    assert all(b0 == b1 for b0, b1, m in zip(before, after, mask, strict=True) if m)
    # build_qp alone: NaN leaves the QP untouched
    qbefore = bytes(ffi.buffer(ffi.addressof(a, "qp")))
    assert core.lib.dp_alloc_build_qp(a, ffi.new("dp_real_t[3]", [0, math.nan, 0]), 0xF) == DP_ERR_NANINF
    assert bytes(ffi.buffer(ffi.addressof(a, "qp"))) == qbefore


def test_tau_matches_numpy(core: ModuleType) -> None:
    d = reference_cfg()
    rng = np.random.default_rng(7)
    cfg = fill_cfg(core, d)
    for _ in range(50):
        f = rng.uniform(0, 65e3, 4)
        al = rng.uniform(-math.pi, math.pi, 4)
        out = core.ffi.new("dp_real_t[3]")
        core.lib.dp_alloc_tau(cfg, core.ffi.new("dp_real_t[]", list(f)), core.ffi.new("dp_real_t[]", list(al)), out)
        x = np.array([t["x_m"] for t in d["thr"]])
        y = np.array([t["y_m"] for t in d["thr"]])
        want = [np.sum(f * np.cos(al)), np.sum(f * np.sin(al)), np.sum(f * (x * np.sin(al) - y * np.cos(al)))]
        rtol = 1e-12 if dtype_of(core) is np.float64 else 2e-6
        np.testing.assert_allclose(list(out), want, rtol=rtol, atol=rtol * 65e3 * 30)


@pytest.mark.parametrize("cap", ["shipped", "converge"])
def test_reference_demand_met_and_counters(core: ModuleType, cap: str) -> None:
    """A reachable demand held for a while is met to 1 % of tau_ref; counters count.

    With the shipped cap (3 per period, D-ALLOC-7) the ramp's solves are cut short and counted, and the
    continuation from their working sets reaches the optimum: once the thrusters have ramped and turned every
    solve converges. (The held point is not the uncapped run's bit for bit: the rate-limited ramp takes another
    path, and with four azimuths the azimuth-change cost holds the azimuths where the path left them, 0.3 deg
    apart here.)"""
    d = reference_cfg()
    if cap == "converge":
        d["max_iter"] = ITER_MAX
    a, _ = new_alloc(core, d)
    tau = [6e4, -3e4, 4e5]
    steps = [solve(core, a, tau, 0xF) for _ in range(300)]
    assert all(s.status == DP_OK for s in steps)
    s = steps[-1]
    tref = np.array([65e3, 65e3, 65e3 * 23.0])
    assert np.all(np.abs(s.residual) < 0.01 * tref), s.residual
    np.testing.assert_allclose(s.residual, np.array(tau) - s.tau_achieved, rtol=1e-5, atol=1e-6 * 65e3)
    cut = [k for k, x in enumerate(steps) if not x.converged]
    assert all(x.iterations <= d["max_iter"] for x in steps)
    assert all(bool(x.flags & FLAG_CAP) == (not x.converged) for x in steps)  # a cut solve is flagged
    assert a.n_calls == 300 and a.n_cap_hits == len(cut) and a.iter_max_seen >= 1
    if cap == "converge":
        assert not cut
    else:
        assert 0 < len(cut) and max(cut) < 100, cut   # cut short while ramping, converged for the last 200
    assert 0 < a.n_saturated < 300  # saturated while the thrusters ramp and turn, not at the end
    s = solve(core, a, [1e7, 0, 0], 0xF)  # far outside the attainable set
    assert a.n_saturated >= 1 and s.status == DP_OK
