"""The shared reference vectors (tests/vectors, written by tests/ref/reference.py) checked through the cffi
modules, in both arithmetic variants: sgn^r and its slope, wrap-to-pi, the SMDO/ADO sequences (eqs. 7, 8, 16), the
ADS sequences (eq. 29) and the control laws (eqs. 25-34, 46, 47, every phi_dot / Theta mode, both NITSM signs).

Tolerances are the C tests' (tests/c/test_*.c): the double build must agree to about 1e-10 relative, the float
build to about 2e-5 of each quantity's scale. A last test compares the NITSM growth rate of the compiled law in a
1-DOF loop with the eigenvalue of the independent linearisation (tests/ref/nitsm_linear.py, D-NITSM-1).
"""

from __future__ import annotations

import importlib
import math
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
VEC = REPO / "tests" / "vectors"
sys.path.insert(0, str(REPO / "tests" / "ref"))
nitsm_linear = importlib.import_module("nitsm_linear")
reference = importlib.import_module("reference")


def is_double(core: ModuleType) -> bool:
    return core.ffi.sizeof("dp_real_t") == 8


def real_max(core: ModuleType) -> float:
    return float(np.finfo(np.float64 if is_double(core) else np.float32).max)


def tol(core: ModuleType, double: float, single: float) -> float:
    return double if is_double(core) else single


def load(name: str) -> tuple[dict[str, np.ndarray], dict[str, int], np.ndarray]:
    params, cols, rows = reference.parse((VEC / name).read_text())
    return params, {c: i for i, c in enumerate(cols)}, rows


def v3(row: np.ndarray, cols: dict[str, int], name: str) -> list[float]:
    i = cols[name + "0"]
    return [float(x) for x in row[i:i + 3]]


def vec(core: ModuleType, x) -> object:
    return core.ffi.new("dp_real_t[3]", [float(v) for v in x])


def arr(c_arr) -> np.ndarray:
    return np.array([c_arr[0], c_arr[1], c_arr[2]], dtype=np.float64)


def model(core: ModuleType, params: dict[str, np.ndarray], with_d: bool = True):
    m = core.ffi.new("dp_model_t *")
    M = params["M"].reshape(3, 3)
    D = params["D"].reshape(3, 3) if with_d and "D" in params else np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            m.M[i][j] = float(M[i, j])
            m.D[i][j] = float(D[i, j])
    assert core.lib.dp_model_init(m) == core.lib.DP_OK
    return m


# ---- math ----------------------------------------------------------------------------------------------------


def test_sgnr_vectors(core: ModuleType) -> None:
    _, c, rows = load("sgnr.txt")
    rtol, atol = tol(core, 1e-13, 2e-6), tol(core, 1e-300, 1e-37)
    mx = real_max(core)
    for row in rows:
        x, r, d = row[c["x"]], row[c["r"]], row[c["delta"]]
        got = core.lib.dp_sgnr(x, r)
        assert abs(got - row[c["sgnr"]]) <= atol + rtol * abs(row[c["sgnr"]]), (x, r)
        want = row[c["slope"]]
        got = core.lib.dp_sgnr_slope(x, r, d)
        if want > mx:
            assert got == mx, (x, r, d)
        else:
            assert abs(got - want) <= atol + rtol * abs(want), (x, r, d, got, want)


def test_wrap_vectors(core: ModuleType) -> None:
    _, c, rows = load("wrap_pi.txt")
    pi = float(np.float64(math.pi) if is_double(core) else np.float32(math.pi))
    exact_max, atol, xtol = (1e12, 1e-14, 1e-22) if is_double(core) else (4e5, 2e-6, 0.0)
    for row in rows:
        x = row[c["x"]]
        got = core.lib.dp_wrap_pi(x)
        assert -pi <= got < pi, x
        if abs(x) <= exact_max:
            d = math.remainder(got - row[c["wrap"]], 2 * math.pi)
            assert abs(d) <= atol + xtol * abs(x), (x, got, row[c["wrap"]])


# ---- observers -----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["obs_smdo.txt", "obs_ado.txt", "obs_ado_clamp.txt"])
def test_observer_vectors(core: ModuleType, name: str) -> None:
    p, c, rows = load(name)
    ffi, lib = core.ffi, core.lib
    m = model(core, p)
    cfg = ffi.new("dp_obs_cfg_t *")
    cfg.kind = int(p["kind"][0])
    for k in ("L_d", "eps0", "K0", "L_hat0", "L_hat_max"):
        setattr(cfg, k, [float(v) for v in p[k]])
    cfg.r = float(p["r"][0])
    obs = ffi.new("dp_obs_t *")
    assert lib.dp_obs_init(obs, cfg, m) == lib.DP_OK
    dt = float(p["dt"][0])
    scale = {n: max(np.abs(rows[:, c[n + "0"]:c[n + "0"] + 3]).max(), 1.0) for n in ("d_hat", "xi_next", "L_hat_next")}
    rtol = tol(core, 1e-9, 1e-4)
    s, d = ffi.new("dp_real_t[3]"), ffi.new("dp_real_t[3]")
    n_clamped = 0
    # step check, state re-synchronised to the reference before every step
    for row in rows:
        nu, tau = vec(core, v3(row, c, "nu")), vec(core, v3(row, c, "tau_T"))
        obs.xi = v3(row, c, "xi")
        obs.L_hat = v3(row, c, "L_hat")
        lib.dp_obs_output(obs, nu, s, d)
        lib.dp_obs_update(obs, nu, tau, dt)
        ref_s = np.array(v3(row, c, "s_do"))
        mask = np.abs(ref_s) >= 1e-6  # a chattering s_do within rounding of 0 may take either sign
        assert np.all(np.abs(arr(s) - ref_s) <= rtol * scale["xi_next"])
        assert np.all((np.abs(arr(d) - v3(row, c, "d_hat")) <= rtol * scale["d_hat"])[mask])
        assert np.all((np.abs(arr(obs.xi) - v3(row, c, "xi_next")) <= rtol * scale["xi_next"])[mask])
        assert np.all((np.abs(arr(obs.L_hat) - v3(row, c, "L_hat_next")) <= rtol * scale["L_hat_next"])[mask])
        n_clamped += int(row[c["clamped"]])
    assert obs.n_lhat_clamped == n_clamped
    # free run from xi = 0
    assert lib.dp_obs_init(obs, cfg, m) == lib.DP_OK
    got = []
    for row in rows:
        nu, tau = vec(core, v3(row, c, "nu")), vec(core, v3(row, c, "tau_T"))
        lib.dp_obs_output(obs, nu, s, d)
        lib.dp_obs_update(obs, nu, tau, dt)
        got.append(arr(d))
    got_a = np.array(got)
    ref = rows[:, c["d_hat0"]:c["d_hat0"] + 3]
    if is_double(core):
        assert np.abs(got_a - ref).max() <= 1e-7 * scale["d_hat"]
    else:
        assert np.all(np.abs(got_a[-50:].mean(0) - ref[-50:].mean(0))
                      <= 0.05 * np.abs(ref[-50:].mean(0)) + 0.02 * scale["d_hat"])


# ---- ADS -----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["ads.txt", "ads_clamp.txt"])
def test_ads_vectors(core: ModuleType, name: str) -> None:
    p, c, rows = load(name)
    ffi, lib = core.ffi, core.lib
    m = model(core, p, with_d=False)
    cfg = ffi.new("dp_ads_cfg_t *")
    cfg.enable = 1
    cfg.K_chi = [float(v) for v in p["K_chi"]]
    cfg.chi_max = [float(v) for v in p["chi_max"]]
    ads = ffi.new("dp_ads_t *")
    assert lib.dp_ads_init(ads, cfg, m) == lib.DP_OK
    dt = float(p["dt"][0])
    scale = np.abs(rows[:, c["chi_next0"]:c["chi_next0"] + 3]).max()
    rtol = tol(core, 1e-12, 1e-5)
    for row in rows:
        ads.chi = v3(row, c, "chi")
        before = ads.n_clamped
        lib.dp_ads_update(ads, vec(core, v3(row, c, "tau_T")), vec(core, v3(row, c, "tau_c")), dt)
        assert np.all(np.abs(arr(ads.chi) - v3(row, c, "chi_next")) <= rtol * scale)
        assert ads.n_clamped - before == int(row[c["clamped"]])
    lib.dp_ads_reset(ads)
    for row in rows:
        lib.dp_ads_update(ads, vec(core, v3(row, c, "tau_T")), vec(core, v3(row, c, "tau_c")), dt)
        assert np.all(np.abs(arr(ads.chi) - v3(row, c, "chi_next")) <= 10 * rtol * scale)


# ---- control laws --------------------------------------------------------------------------------------------

LAW_IN = ["eta", "nu", "eta_d", "eta_d_dot", "eta_d_ddot", "s_do", "d_hat", "chi", "tau_T"]
LAW_SIG = ["e_eta", "phi", "phi_dot", "e_v", "e_v_tilde", "s_v", "theta", "tau0", "tau1", "tau_c", "e_v_dot"]
LAW_ST = ["int_sgn", "phi_prev", "phi_dot_filt", "tau_s", "nitsm_int"]


def law_cfg(core: ModuleType, p: dict[str, np.ndarray]):
    cfg = core.ffi.new("dp_law_cfg_t *")
    names = {"k1": "nitsm_k1", "k2": "nitsm_k2", "k3": "nitsm_k3", "k4": "nitsm_k4"}
    for k in ("K1", "eps1", "lambda", "K2", "eps2", "phidot_delta", "theta_delta", "k1", "k2", "k3", "k4",
              "tau_max", "int_max"):
        setattr(cfg, names.get(k, k), [float(v) for v in p[k]])
    for k in ("r1", "rho", "r2", "phidot_tau_s"):
        setattr(cfg, k, float(p[k][0]))
    return cfg


def law_in(core: ModuleType, vals: dict[str, list[float]], k_chi, dt: float):
    """A dp_law_in_t from the named input vectors (missing ones are zero); K_chi is the ADS's (eq. 34)."""
    lin = core.ffi.new("dp_law_in_t *")
    for n in LAW_IN:
        setattr(lin, n, [float(v) for v in vals.get(n, [0.0, 0.0, 0.0])])
    lin.K_chi = [float(v) for v in k_chi]
    lin.dt_s = dt
    return lin


def test_law_vectors(core: ModuleType) -> None:
    p, c, rows = load("law.txt")
    ffi, lib = core.ffi, core.lib
    m = model(core, p)
    cfg = law_cfg(core, p)
    law = ffi.new("dp_law_t *")
    sig = ffi.new("dp_law_signals_t *")
    rtol = tol(core, 1e-10, 2e-5)
    D = p["D"].reshape(3, 3)
    lam = p["lambda"]
    for n_row, row in enumerate(rows):
        cfg.kind, cfg.phidot_mode = int(row[c["kind"]]), int(row[c["phidot_mode"]])
        cfg.theta_mode, cfg.nitsm_sign = int(row[c["theta_mode"]]), int(row[c["nitsm_sign"]])
        assert lib.dp_law_init(law, cfg, m) == lib.DP_OK
        law.have_prev = int(row[c["have_prev"]])
        for n in LAW_ST:
            setattr(law, n, v3(row, c, n))
        ins = [vec(core, v3(row, c, n)) for n in LAW_IN]
        dt = float(row[c["dt"]])
        lib.dp_law_compute(law, law_in(core, {n: v3(row, c, n) for n in LAW_IN}, p["K_chi"], dt), sig)
        # scales (see tests/c/test_law.c): forces judged against the terms they are summed from; Theta against
        # the sensitivity of 1/(3 s) (or s/(3 delta^2)) to the rounding of s_v
        ref = {n: np.array(v3(row, c, n)) for n in LAW_SIG}
        nu, d_hat, s_do = (np.array(v3(row, c, n)) for n in ("nu", "d_hat", "s_do"))
        psi = float(ins[0][2])
        J = reference.rot(psi)
        q = float(ref["e_eta"] @ (J @ ref["e_v"]))
        s_scale = np.abs(ref["e_v_tilde"]) + np.abs(lam * np.array(v3(row, c, "int_sgn"))) + np.abs(s_do) + 1.0
        inside = (cfg.theta_mode == 1) & (np.abs(ref["s_v"]) < p["theta_delta"])
        deriv = np.where(inside, 1.0 / (3.0 * p["theta_delta"] ** 2), 1.0 / (3.0 * ref["s_v"] ** 2 + 1e-300))
        tscale = np.ones(3) if cfg.theta_mode == 2 else s_scale * deriv + 1.0
        fscale = (np.abs(ref["tau0"]) + np.abs(ref["tau1"]) + np.abs(D) @ np.abs(nu) + np.abs(d_hat) + 1.0
                  + tscale * abs(q))
        for n in LAW_SIG:
            scale = fscale if n in ("tau0", "tau1", "tau_c") else (tscale if n == "theta" else np.ones(3))
            got = arr(getattr(sig, n))
            assert np.all(np.abs(got - ref[n]) <= rtol * (np.abs(ref[n]) + scale)), (n_row, n, got, ref[n])
        for n in ("tau_clamped", "theta_reg", "phidot_reg"):
            assert getattr(sig, n) == int(row[c[n]]), (n_row, n)
        before = law.n_int_clamped
        lib.dp_law_update(law, sig, dt)
        for n in LAW_ST:
            if n in ("phi_prev", "phi_dot_filt") and cfg.phidot_mode != 2:
                continue
            want = np.array(v3(row, c, n + "_next"))
            scale = fscale if n == "tau_s" else np.ones(3)
            assert np.all(np.abs(arr(getattr(law, n)) - want) <= rtol * (np.abs(want) + scale)), (n_row, n)
        assert law.n_int_clamped - before == int(row[c["int_clamped"]])


def test_nitsm_growth_matches_linearisation(core: ModuleType) -> None:
    """D-NITSM-1: the compiled NITSM law (printed +k1) grows at the rate of the independent linearisation."""
    ffi, lib = core.ffi, core.lib
    p = {"M": np.diag([1.610242e6, 2.18685e6, 4.2522e8]).ravel(), "D": reference.D_PAPER.ravel()}
    m = model(core, p)
    lin = nitsm_linear.analyse()
    for sign, name in ((1, "PRINTED (+k1 sigma)"), (0, "CORRECTED (-k1 sigma)")):
        g = reference.paper_gains()
        cfg = law_cfg(core, {**{k: np.atleast_1d(v) for k, v in g.items()}})
        cfg.kind, cfg.phidot_mode, cfg.theta_mode, cfg.nitsm_sign = 2, 0, 1, sign
        cfg.eps1, cfg.nitsm_k2 = [0.0] * 3, [0.0] * 3
        cfg.tau_max, cfg.int_max = [1e12] * 3, [1e12] * 3
        law = ffi.new("dp_law_t *")
        assert lib.dp_law_init(law, cfg, m) == lib.DP_OK
        sig = ffi.new("dp_law_signals_t *")
        x, u, dt = 0.01, 0.0, 0.1
        tau_prev = [0.0, 0.0, 0.0]
        sig_abs = []
        for _ in range(601):
            lib.dp_law_compute(law, law_in(core, {"eta": [x, 0, 0], "nu": [u, 0, 0], "tau_T": tau_prev},
                                           [0.58, 0.45, 0.25], dt), sig)
            lib.dp_law_update(law, sig, dt)
            sig_abs.append(abs(sig.s_v[0]))
            tau_prev = list(arr(sig.tau_c))
            for _ in range(10):
                h = dt / 10
                x += h * u
                u += h * (tau_prev[0] - reference.D_PAPER[0, 0] * u) / 1.610242e6
        rate = math.log(sig_abs[600] / sig_abs[200]) / 40.0
        if sign:
            assert abs(rate - lin[name]["rate_disc"]) < 0.005, (rate, lin[name])
            assert lin[name]["max_re_cont"] == pytest.approx(0.1, abs=1e-9)
        else:
            assert rate < 0.0 and lin[name]["spectral_radius"] < 1.0


# ---- navigation estimator (tests/ref/nav_ref.py, nav_*.txt) ----------------------------------------------------

NAV_EST = ["eta_hat", "nu_hat", "eta_wf", "b_hat"]
NAV_CNT = {"n_pos_acc": ("n_accepted", 0), "n_pos_rej": ("n_rejected", 0), "n_hdg_acc": ("n_accepted", 1),
           "n_hdg_rej": ("n_rejected", 1), "n_ref_nan": ("n_refused_naninf", None),
           "n_ref_rng": ("n_refused_range", None)}


def test_nav_catchup_sequence_locks_out_an_estimator_without_the_catch_up_gate() -> None:
    """nav_catchup.txt exercises the catch-up gate (D-NAV-13): the same sequence through the numpy reference with
    the gate held at 0 rejects every fix after the first back (the age-0 gate is tighter than the 8.5 m the
    estimate is off) and stays stale; with it none is rejected and the estimate returns to the fixes."""
    import nav_ref

    class NoCatchUp(nav_ref.Nav):
        def _gate(self, kind: str, innov2: float, flags_out: list) -> int:
            setattr(self, kind + "_hold", 0.0)
            use = super()._gate(kind, innov2, flags_out)
            setattr(self, kind + "_hold", 0.0)
            return use

    def final(cls: type) -> tuple[int, int, float]:
        saved, nav_ref.Nav = nav_ref.Nav, cls
        try:  # the generator of nav_catchup.txt (all_files), through cls
            text = nav_ref.gen_seq(nav_ref.M_PAPER, nav_ref.D_PAPER, "x", 14, 900, 1.0, False, catch_up=True)
        finally:
            nav_ref.Nav = saved
        p, c, r = reference.parse(text)
        ci = {n: i for i, n in enumerate(c)}
        return int(r[-1, ci["n_pos_rej"]]), int(r[-1, ci["out_flags"]]), float(r[-1, ci["y0"]] - r[-1, ci["eta_hat0"]])

    rej, flags, err = final(NoCatchUp)
    assert rej > 200 and flags & nav_ref.FLAG_POS_STALE and abs(err) > 4.0, (rej, flags, err)
    rej, flags, err = final(nav_ref.Nav)
    assert rej == 0 and flags == 0 and abs(err) < 1.0, (rej, flags, err)
    # and that is the sequence of the committed file (the C and cffi runs are held to it)
    _, cols, rows = load("nav_catchup.txt")
    assert int(rows[-1, cols["n_pos_rej"]]) == 0 and int(rows[-1, cols["out_flags"]]) == 0


@pytest.mark.parametrize("name", ["nav_seq.txt", "nav_gen.txt", "nav_explicit.txt", "nav_catchup.txt", "nav_vel.txt"])
def test_nav_vectors(core: ModuleType, name: str) -> None:
    """Free run of dp_nav_step over the reference sequence: status, flags and counters equal; estimates within
    1e-9 (double) / 2e-4 (positions, bias) and 1e-3 (velocities) (float) of each quantity's scale, as test_nav.c."""
    p, c, rows = load(name)
    ffi, lib = core.ffi, core.lib
    m = model(core, p)
    cfg = ffi.new("dp_nav_cfg_t *")
    cfg.mode = lib.DP_NAV_MODE_WAVE_FILTER
    for k in ("omega0_rad_s", "lambda", "zeta_n", "omega_c_rad_s", "T_b_s", "k3", "k4", "K11", "K12", "K2"):
        setattr(cfg, k, [float(v) for v in p[k]])
    cfg.explicit_gains = int(p["explicit_gains"][0])
    for k in ("gate_pos_m", "gate_pos_rate_m_s", "gate_hdg_rad", "gate_hdg_rate_rad_s", "stale_pos_s",
              "stale_hdg_s", "corr_dt_max_s", "lag_max_s"):
        setattr(cfg, k, float(p[k][0]))
    cfg.reacq_n = int(p["reacq_n"][0])
    if "vel_aid" in p:  # velocity aiding (D-NAV-14): nav_vel.txt
        cfg.vel_aid = int(p["vel_aid"][0])
        for k in ["vel_drive_rad_s"] + [f"L_{a}_{q}" for a in "pv" for q in ("xi1", "xi2", "xi3", "eta", "nu", "b")]:
            setattr(cfg, k, [float(v) for v in p[k]])
        for k in ("gate_vel_m_s", "gate_vel_rad_s", "stale_vel_s"):
            setattr(cfg, k, float(p[k][0]))
    nav = ffi.new("dp_nav_t *")
    assert lib.dp_nav_init(nav, cfg, m, float(p["dt"][0])) == lib.DP_OK
    scale = {n: np.maximum(np.abs(rows[:, c[n + "0"]:c[n + "0"] + 3]).max(axis=0), 1.0) for n in NAV_EST}
    rtol = {"eta_hat": tol(core, 1e-9, 2e-4), "eta_wf": tol(core, 1e-9, 2e-4), "b_hat": tol(core, 1e-9, 1e-3),
            "nu_hat": tol(core, 1e-9, 1e-3)}
    meas = ffi.new("dp_nav_meas_t *")
    out = ffi.new("dp_nav_out_t *")
    for k, row in enumerate(rows):
        meas.flags = int(row[c["flags"]])
        meas.eta = [float(row[c["y0"] + i]) for i in range(3)]
        meas.pos_lag_s = float(row[c["pos_lag"]])
        meas.hdg_lag_s = float(row[c["hdg_lag"]])
        if "nu0" in c:
            meas.nu = v3(row, c, "nu")
        st = lib.dp_nav_step(nav, meas, vec(core, v3(row, c, "tau_T")), out)
        assert st == int(row[c["status"]]), k
        assert out.flags == int(row[c["out_flags"]]), k
        if "n_vel_acc" in c:
            assert (nav.n_vel_accepted, nav.n_vel_rejected) == (int(row[c["n_vel_acc"]]), int(row[c["n_vel_rej"]])), k
        for col, (field_name, idx) in NAV_CNT.items():
            got = getattr(nav, field_name) if idx is None else getattr(nav, field_name)[idx]
            assert got == int(row[c[col]]), (k, col)
        for n in NAV_EST:
            d = arr(getattr(out, n)) - np.array(v3(row, c, n))
            if n == "eta_hat":
                d[2] = math.remainder(d[2], 2 * math.pi)
            assert np.all(np.abs(d) <= rtol[n] * scale[n]), (k, n, d)


def test_nav_default_tuning_stable() -> None:
    """D-NAV-7: the shipped [nav] defaults (config/holdfast.toml) are nav_ref's, and the full 15-state estimator
    loop, linearised, is stable for every position sample interval up to stale_pos_s (heading every period)."""
    import tomllib

    nav_ref = importlib.import_module("nav_ref")
    toml = tomllib.loads((REPO / "config" / "holdfast.toml").read_text())["nav"]
    for k, v in nav_ref.DEFAULT.items():
        assert np.allclose(toml[k], v), k
    n_stale = int(round(nav_ref.DEFAULT["stale_pos_s"] / 0.1))
    rho = [max(abs(np.linalg.eigvals(nav_ref.loop_matrix(nav_ref.DEFAULT, nav_ref.M_PAPER, nav_ref.D_PAPER, 0.1, n))))
           for n in range(1, n_stale + 1)]
    assert max(rho) < 0.999, rho
