#!/usr/bin/env python3
"""Independent numpy reference of the core equations and writer of the shared test vectors.

    reference.py --out tests/vectors        write every vector file
    reference.py --check tests/vectors      regenerate in memory and compare numerically with the files

Zhang et al., JMSE 2022, 10, 1034: eqs. (7), (8) SMDO, (16) ADO, (25)-(34) FTC, (46) SFTC, (47) NITSM, (29) ADS.
Everything here is written from the paper and firmware/core/*.h, in float64, without reading the C sources: the
C tests (tests/c/test_*.c, float and double builds) and tests/python/test_core_vectors.py (cffi, both variants)
read the files this script writes, each with its own stated tolerance.

Every input written to a file is first rounded to float32, so the float build and the double build see the same
numbers; the expected outputs are the float64 evaluation of those inputs.

File format (tests/c/vec_reader.h reads it): ``#`` comment lines; ``@name v1 v2 ...`` parameter lines;
``@columns c1 c2 ...`` names the columns; every other line is one row of numbers (``inf`` = saturates to the
build's DP_REAL_MAX).
"""

from __future__ import annotations

import argparse
import decimal
import math
import sys
from pathlib import Path

import numpy as np

# ------------------------------------------------------------------------------------------------------------------
# constants of the contract (dp_law.c numerical guards, documented in docs/deviations.md D-LAW-3)
# ------------------------------------------------------------------------------------------------------------------
SLOPE_CAP = 1.0e30
PHIDOT_MAX = 1.0e6
THETA_MAX = 1.0e30

# paper section 4
M_PAPER = np.diag([1.610242e6, 2.18685e6, 4.2522e8])
D_PAPER = np.array([[6.59397e2, 0.0, 0.0], [0.0, 1.018375e3, 3.501e4], [0.0, 2.187e4, 3.3566e5]])
# a symmetric, non-diagonal inertia matrix (exercises M^-1 and the M |s_do| product off the diagonal)
M_GEN = np.array([[2.0e6, 1.5e5, -3.0e5], [1.5e5, 3.0e6, 4.0e6], [-3.0e5, 4.0e6, 4.0e8]])

KIND = {"FTC": 0, "SFTC": 1, "NITSM": 2}
PHIDOT = {"PRINTED": 0, "REGULARISED": 1, "DIFF": 2}
THETA = {"PRINTED": 0, "REGULARISED": 1, "OFF": 2}
SIGN = {"CORRECTED": 0, "PRINTED": 1}


def f32(x):
    """Round to float32 and back (inputs shared by both builds)."""
    return np.asarray(x, dtype=np.float64).astype(np.float32).astype(np.float64)


# ------------------------------------------------------------------------------------------------------------------
# math (section 2.2 notation)
# ------------------------------------------------------------------------------------------------------------------
def sgnr(x, r):
    """sgn^r(x) = |x|^r sgn(x); exactly 0 at 0."""
    x = np.asarray(x, dtype=np.float64)
    return np.sign(x) * np.abs(x) ** r


def sgnr_slope(x, r, delta):
    """r max(|x|, delta)^(r-1); r >= 1 -> r; argument 0 -> +inf (the builds saturate at DP_REAL_MAX)."""
    if r >= 1.0:
        return float(r)
    a = max(abs(float(x)), float(delta))
    if a == 0.0:
        return math.inf
    with np.errstate(over="ignore"):
        v = r * a ** (r - 1.0)
    return float(v)


_TWO_PI_DEC = decimal.Decimal(
    "6.28318530717958647692528676655900576839433879875021164194988918461563281257241799725606965068423413596"
)


def wrap_exact(x: float) -> float:
    """x wrapped to [-pi, pi) with 100-digit arithmetic (reference for any float32-representable x)."""
    with decimal.localcontext() as ctx:
        ctx.prec = 120
        d = decimal.Decimal(x)
        k = (d / _TWO_PI_DEC + decimal.Decimal("0.5")).to_integral_value(rounding=decimal.ROUND_FLOOR)
        return float(d - k * _TWO_PI_DEC)


def wrap(x):
    """Vectorised float64 wrap to [-pi, pi) (the reference's own, for the law)."""
    return np.mod(np.asarray(x) + np.pi, 2.0 * np.pi) - np.pi


def rot(psi):
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def drot_t(psi):
    """d J^T(psi) / d psi."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[-s, c, 0.0], [-c, -s, 0.0], [0.0, 0.0, 0.0]])


# ------------------------------------------------------------------------------------------------------------------
# observers, eqs. (7), (8), (16)
# ------------------------------------------------------------------------------------------------------------------
class Observer:
    def __init__(self, kind: str, M, D, L_d, eps0, r, K0, L_hat0, L_hat_max):
        self.kind = kind
        self.M, self.D = np.asarray(M, float), np.asarray(D, float)
        self.Minv = np.linalg.inv(self.M)
        self.L_d, self.eps0, self.r = np.asarray(L_d, float), np.asarray(eps0, float), float(r)
        self.K0, self.L_hat_max = np.asarray(K0, float), np.asarray(L_hat_max, float)
        self.xi = np.zeros(3)
        self.L_hat = np.asarray(L_hat0, float).copy() if kind == "ADO" else self.L_d.copy()

    def output(self, nu):
        if self.kind == "NONE":
            return np.zeros(3), np.zeros(3)
        s = self.xi - nu                                           # eq. 7
        L = self.L_hat if self.kind == "ADO" else self.L_d
        d_hat = -L * np.sign(s) - self.eps0 * sgnr(s, self.r)     # eq. 8
        return s, d_hat

    def update(self, nu, tau_T, dt):
        if self.kind == "NONE":
            return False
        s, d_hat = self.output(nu)
        xi_dot = self.Minv @ (d_hat + tau_T - self.D @ nu)         # eq. 7
        clamped = False
        if self.kind == "ADO":
            L = self.L_hat + dt * (-self.K0 * self.L_hat + self.M @ np.abs(s))   # eq. 16
            Lc = np.clip(L, 0.0, self.L_hat_max)
            clamped = bool(np.any(Lc != L))
            self.L_hat = Lc
        self.xi = self.xi + dt * xi_dot
        return clamped


# ------------------------------------------------------------------------------------------------------------------
# ADS, eq. (29)
# ------------------------------------------------------------------------------------------------------------------
def ads_step(chi, tau_T, tau_c, Minv, K_chi, chi_max, dt):
    c = chi + dt * (-K_chi * np.arctan(chi) + Minv @ (tau_T - tau_c))
    cc = np.clip(c, -chi_max, chi_max)
    return cc, bool(np.any(cc != c))


# ------------------------------------------------------------------------------------------------------------------
# control laws, eqs. (25)-(34), (46), (47)
# ------------------------------------------------------------------------------------------------------------------
def law_compute(g: dict, st: dict, kind, phidot_mode, theta_mode, inp: dict) -> dict:
    """One evaluation of the law (pure). g: gains and model; st: states; inp: inputs."""
    M, D = g["M"], g["D"]
    eta, nu = inp["eta"], inp["nu"]
    psi = eta[2]
    out = {}
    e = eta - inp["eta_d"]
    e[2] = wrap(e[2])                                                  # eq. 25
    J = rot(psi)
    w = -g["K1"] * e - g["eps1"] * sgnr(e, g["r1"]) + inp["eta_d_dot"]
    phi = J.T @ w                                                      # eq. 27
    phidot_reg = False
    if phidot_mode == "DIFF":
        if st["have_prev"] and inp["dt"] > 0:
            a = inp["dt"] / (g["phidot_tau_s"] + inp["dt"])
            raw = (phi - st["phi_prev"]) / inp["dt"]
            phi_dot = st["phi_dot_filt"] + a * (raw - st["phi_dot_filt"])
        else:
            phi_dot = np.zeros(3)
    else:
        e_dot = J @ nu - inp["eta_d_dot"]                              # eq. 26
        slope = np.zeros(3)
        for i in range(3):
            delta = g["phidot_delta"][i] if phidot_mode == "REGULARISED" else 0.0
            sl = sgnr_slope(e[i], g["r1"], delta)
            if phidot_mode == "REGULARISED" and g["r1"] < 1 and abs(e[i]) < delta and g["eps1"][i] > 0:
                phidot_reg = True
            if sl > SLOPE_CAP:
                sl = SLOPE_CAP
                if g["eps1"][i] > 0:
                    phidot_reg = True
            slope[i] = sl
        w_dot = -g["K1"] * e_dot - g["eps1"] * slope * e_dot + inp["eta_d_ddot"]
        phi_dot = nu[2] * (drot_t(psi) @ w) + J.T @ w_dot
    pc = np.clip(phi_dot, -PHIDOT_MAX, PHIDOT_MAX)
    phidot_reg = phidot_reg or bool(np.any(pc != phi_dot))
    phi_dot = pc
    e_v = nu - phi                                                     # eq. 28
    chi = inp["chi"] if kind == "FTC" else np.zeros(3)
    e_vt = e_v - chi                                                   # eq. 30
    theta = np.zeros(3)
    theta_reg = False
    e_v_dot = np.zeros(3)
    if kind == "NITSM":
        e_v_dot = np.linalg.solve(M, inp["tau_T"] - D @ nu + inp["d_hat"]) - phi_dot
        s_v = e_v_dot + g["k4"] * e_v + g["k3"] * st["nitsm_int"] + inp["s_do"]          # eq. 47 sigma
        tau0 = st["tau_s"].copy()
        tau1 = D @ nu + M @ phi_dot - inp["d_hat"]                                           # eq. 47
    else:
        s_v = e_vt + g["lambda"] * st["int_sgn"] + inp["s_do"]                              # eq. 32
        for i in range(3):
            s = s_v[i]
            if theta_mode == "OFF":
                t = 0.0
            elif theta_mode == "REGULARISED" and abs(s) < g["theta_delta"][i]:
                t = s / (3.0 * g["theta_delta"][i] ** 2)
                theta_reg = True
            elif s != 0.0:
                t = 1.0 / (3.0 * s)                                                          # eq. 34 Theta
            else:
                t, theta_reg = 0.0, True
            if abs(t) > THETA_MAX:
                t, theta_reg = math.copysign(THETA_MAX, t), True
            theta[i] = t
        tau0 = -M @ (g["K2"] * s_v + g["eps2"] * sgnr(s_v, g["r2"]))                         # eq. 34
        q = float(e @ (J @ e_v))
        tau1 = D @ nu - inp["d_hat"] + M @ (phi_dot - g["lambda"] * sgnr(e_vt, g["rho"])
                                            - g["K_chi"] * np.arctan(chi)) - theta * q      # eq. 34 / 46
    tau = tau0 + tau1
    tau_c = np.clip(tau, -g["tau_max"], g["tau_max"])
    out.update(e_eta=e, phi=phi, phi_dot=phi_dot, e_v=e_v, e_v_tilde=e_vt, s_v=s_v, theta=theta, tau0=tau0,
               tau1=tau1, tau_c=tau_c, e_v_dot=e_v_dot, tau_clamped=bool(np.any(tau_c != tau)),
               theta_reg=theta_reg, phidot_reg=phidot_reg)
    return out


def law_update(g: dict, st: dict, kind, phidot_mode, sign, sig: dict, dt) -> tuple[dict, bool]:
    """Forward-Euler state advance (eq. 32 integral, eq. 47 tau_s and integral, DIFF filter)."""
    st = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in st.items()}
    clamped = False
    if kind == "NITSM":
        k1s = 1.0 if sign == "PRINTED" else -1.0
        w = sig["e_v_dot"] + g["k4"] * sig["e_v"]
        gg = k1s * g["k1"] * sig["s_v"] - g["k2"] * np.sign(sig["s_v"]) - g["k3"] * w - g["k4"] * sig["e_v_dot"]
        ni = st["nitsm_int"] + dt * w
        nic = np.clip(ni, -g["int_max"], g["int_max"])
        ts = st["tau_s"] + dt * (g["M"] @ gg)
        tsc = np.clip(ts, -g["tau_max"], g["tau_max"])
        clamped = bool(np.any(nic != ni) or np.any(tsc != ts))
        st["nitsm_int"], st["tau_s"] = nic, tsc
    else:
        ii = st["int_sgn"] + dt * sgnr(sig["e_v_tilde"], g["rho"])
        iic = np.clip(ii, -g["int_max"], g["int_max"])
        clamped = bool(np.any(iic != ii))
        st["int_sgn"] = iic
    if phidot_mode == "DIFF":
        st["phi_prev"], st["phi_dot_filt"], st["have_prev"] = sig["phi"].copy(), sig["phi_dot"].copy(), 1
    return st, clamped


def paper_gains(M=M_PAPER, D=D_PAPER) -> dict:
    """Section 4 gains (config/holdfast.toml) plus holdfast's regularisation constants."""
    return {
        "M": np.asarray(M, float), "D": np.asarray(D, float),
        "K1": np.array([0.055, 0.045, 0.035]), "eps1": np.full(3, 0.01), "r1": 0.6,
        "lambda": np.full(3, 0.05), "rho": 0.8, "K2": np.array([0.031, 0.023, 0.035]),
        "eps2": np.array([0.03, 0.03, 0.012]), "r2": 0.6, "K_chi": np.array([0.58, 0.45, 0.25]),
        "phidot_delta": np.array([0.05, 0.05, 0.001]), "phidot_tau_s": 0.5,
        "theta_delta": np.array([0.01, 0.01, 0.001]),
        "k1": np.full(3, 0.1), "k2": np.full(3, 1e-3), "k3": np.full(3, 0.1), "k4": np.ones(3),
        "tau_max": np.array([1.0e6, 1.0e6, 1.0e8]), "int_max": np.array([1.0e3, 1.0e3, 1.0e3]),
    }


def zero_state() -> dict:
    z = np.zeros(3)
    return {"int_sgn": z.copy(), "phi_prev": z.copy(), "phi_dot_filt": z.copy(), "have_prev": 0,
            "tau_s": z.copy(), "nitsm_int": z.copy()}


# ------------------------------------------------------------------------------------------------------------------
# vector files
# ------------------------------------------------------------------------------------------------------------------
def fmt(v) -> str:
    v = float(v)
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(v)


class VecFile:
    def __init__(self, title: str):
        self.lines = [f"# {title}", "# generated by tests/ref/reference.py (make vectors): do not edit"]
        self.ncols = 0

    def param(self, name: str, values) -> None:
        vals = np.atleast_1d(np.asarray(values, dtype=np.float64)).ravel()
        self.lines.append("@" + name + " " + " ".join(fmt(v) for v in vals))

    def columns(self, names: list[str]) -> None:
        self.ncols = len(names)
        self.lines.append("@columns " + " ".join(names))

    def row(self, values) -> None:
        vals = np.concatenate([np.atleast_1d(np.asarray(v, dtype=np.float64)).ravel() for v in values])
        assert len(vals) == self.ncols, (len(vals), self.ncols)
        self.lines.append(" ".join(fmt(v) for v in vals))

    def text(self) -> str:
        return "\n".join(self.lines) + "\n"


def v3(name: str) -> list[str]:
    return [f"{name}{i}" for i in range(3)]


def gen_sgnr() -> str:
    f = VecFile("sgn^r(x) and its slope r max(|x|,delta)^(r-1): columns x r delta sgnr slope")
    f.columns(["x", "r", "delta", "sgnr", "slope"])
    rng = np.random.default_rng(1)
    xs = list(f32(rng.uniform(-10, 10, 40))) + list(f32(10.0 ** rng.uniform(-12, 6, 20)))
    xs += [0.0, -0.0, 1.0, -1.0, 1e-30, -1e-30, 1e-38, 1.4e-45, -1.4e-45, 1e30, -3.0e38, 0.5, 1e-7]
    xs = [float(f32(x)) for x in xs]
    rs = [0.6, 0.8, 1.0, 0.01, 0.5, 0.999]
    deltas = [0.0, 0.05, 1e-3]
    for i, x in enumerate(xs):
        for j, r in enumerate(rs):
            r = float(f32(r))
            d = float(f32(deltas[(i + j) % len(deltas)]))
            f.row([x, r, d, float(sgnr(x, r)), sgnr_slope(x, r, d)])
        # every x also without floor, to pin the unregularised slope
        f.row([x, float(f32(0.6)), 0.0, float(sgnr(x, float(f32(0.6)))), sgnr_slope(x, float(f32(0.6)), 0.0)])
    return f.text()


def gen_wrap() -> str:
    f = VecFile("wrap to [-pi, pi) of float32-representable angles, exact (120-digit) reference: columns x wrap")
    f.columns(["x", "wrap"])
    rng = np.random.default_rng(2)
    xs = list(f32(rng.uniform(-7, 7, 40))) + list(f32(rng.uniform(-1e3, 1e3, 40)))
    xs += list(f32(rng.uniform(-4e5, 4e5, 20))) + list(f32(rng.uniform(-1e6, 1e6, 10)))
    pi32 = float(f32(math.pi))
    edge = [0.0, -0.0, math.pi, -math.pi, pi32, -pi32, 2 * math.pi, -2 * math.pi, 3 * math.pi, -3 * math.pi,
            1e-30, 100 * math.pi, 1001 * math.pi, 1e3, 1e5, 4e5, 1e6, 1e7, 1e10, 1e15, 1e20, 1e30, 3.0e38, -3.0e38]
    xs += [float(f32(x)) for x in edge]
    for x in xs:
        x = float(x)
        f.row([x, wrap_exact(x)])
    return f.text()


def disturbance(t: float) -> np.ndarray:
    """Synthetic slowly time-varying environmental load (N, N, N m), of the paper's Case 1 order."""
    return np.array([8.0e3 + 3.0e3 * math.sin(0.05 * t), -1.5e3 + 1.0e3 * math.sin(0.11 * t + 1.0),
                     2.0e4 * math.sin(0.03 * t) + 5.0e3])


def gen_obs(kind: str, M, D, L_hat_max, steps: int, title: str) -> str:
    dt = 0.1
    L_d, eps0, r, K0, L_hat0 = [1.3e4, 0.2e4, 1.0e4], [8.0, 8.0, 8.0], 0.6, [1.5, 1.5, 1.5], [0.0, 0.0, 0.0]
    raw = {"M": M, "D": D, "L_d": L_d, "eps0": eps0, "r": r, "K0": K0, "L_hat0": L_hat0, "L_hat_max": L_hat_max,
           "dt": dt}
    p = {k: f32(v) for k, v in raw.items()}
    obs = Observer(kind, p["M"], p["D"], p["L_d"], p["eps0"], p["r"], p["K0"], p["L_hat0"], p["L_hat_max"])
    f = VecFile(f"{kind} observer sequence (eqs. 7, 8, 16), {title}: plant M nu_dot = tau_T - D nu + d(t), "
                "Euler with 10 substeps; each row one control step")
    f.param("kind", {"NONE": 0, "SMDO": 1, "ADO": 2}[kind])
    for k in ("M", "D", "L_d", "eps0", "r", "K0", "L_hat0", "L_hat_max", "dt"):
        f.param(k, p[k])
    f.columns(v3("nu") + v3("tau_T") + v3("xi") + v3("L_hat") + v3("s_do") + v3("d_hat") + v3("xi_next")
              + v3("L_hat_next") + ["clamped"])
    # plant (the truth) and a tau_T that is not a function of the observer
    Mp, Dp = np.asarray(M, float), np.asarray(D, float)
    nu = np.array([0.05, -0.02, 0.001])
    t = 0.0
    for _ in range(steps):
        tau_T = f32(np.array([-4.0e3 + 6.0e3 * math.sin(0.07 * t), 2.0e3 * math.cos(0.13 * t),
                              -1.0e4 + 1.5e4 * math.sin(0.05 * t + 0.3)]) - 0.5 * Dp @ nu)
        nu_in = f32(nu)
        xi0, L0 = obs.xi.copy(), obs.L_hat.copy()
        s, d_hat = obs.output(nu_in)
        cl = obs.update(nu_in, tau_T, float(p["dt"]))
        f.row([nu_in, tau_T, xi0, L0, s, d_hat, obs.xi, obs.L_hat, float(cl)])
        # the measurement for the next sample comes from the plant, which is integrated separately
        for _ in range(10):
            nu = nu + (dt / 10) * np.linalg.solve(Mp, tau_T - Dp @ nu + disturbance(t))
            t += dt / 10
    return f.text()


def gen_ads(M, K_chi, chi_max, steps: int, title: str, seed: int) -> str:
    dt = 0.1
    p = {k: f32(v) for k, v in {"M": M, "K_chi": K_chi, "chi_max": chi_max, "dt": dt}.items()}
    Minv = np.linalg.inv(p["M"])
    rng = np.random.default_rng(seed)
    f = VecFile(f"ADS sequence (eq. 29), {title}: columns tau_T tau_c chi chi_next clamped")
    for k in ("M", "K_chi", "chi_max", "dt"):
        f.param(k, p[k])
    f.columns(v3("tau_T") + v3("tau_c") + v3("chi") + v3("chi_next") + ["clamped"])
    chi = np.zeros(3)
    for k in range(steps):
        tau_c = f32(rng.uniform(-1, 1, 3) * np.array([3e5, 3e5, 5e6]))
        # produced force: a saturated version of the command for a stretch, then the command itself
        if k < steps // 2:
            tau_T = f32(np.clip(tau_c, -np.array([1e5, 1e5, 1e6]), np.array([1e5, 1e5, 1e6])))
        else:
            tau_T = f32(tau_c * 0.98)
        nxt, cl = ads_step(chi, tau_T, tau_c, Minv, p["K_chi"], p["chi_max"], float(p["dt"]))
        f.row([tau_T, tau_c, chi, nxt, float(cl)])
        chi = nxt
    return f.text()


LAW_INPUTS = ["eta", "nu", "eta_d", "eta_d_dot", "eta_d_ddot", "s_do", "d_hat", "chi", "tau_T"]
LAW_STATE = ["int_sgn", "phi_prev", "phi_dot_filt", "tau_s", "nitsm_int"]
LAW_SIG = ["e_eta", "phi", "phi_dot", "e_v", "e_v_tilde", "s_v", "theta", "tau0", "tau1", "tau_c", "e_v_dot"]


def gen_law(seed: int = 7) -> str:
    g = {k: (f32(v) if isinstance(v, np.ndarray) else float(f32(v))) for k, v in paper_gains().items()}
    f = VecFile("control laws (eqs. 25-34, 46, 47): one row = config codes, inputs, states, signals of "
                "dp_law_compute and the states after dp_law_update")
    f.param("M", g["M"])
    f.param("D", g["D"])
    for k in ("K1", "eps1", "r1", "lambda", "rho", "K2", "eps2", "r2", "K_chi", "phidot_delta", "phidot_tau_s",
              "theta_delta", "k1", "k2", "k3", "k4", "tau_max", "int_max"):
        f.param(k, g[k])
    cols = ["kind", "phidot_mode", "theta_mode", "nitsm_sign", "dt"]
    for n in LAW_INPUTS:
        cols += v3(n)
    cols += ["have_prev"]
    for n in LAW_STATE:
        cols += v3(n)
    for n in LAW_SIG:
        cols += v3(n)
    cols += ["tau_clamped", "theta_reg", "phidot_reg"]
    for n in LAW_STATE:
        cols += v3(n + "_next")
    cols += ["int_clamped"]
    f.columns(cols)
    rng = np.random.default_rng(seed)
    configs = []
    for kind in ("FTC", "SFTC"):
        for pm in PHIDOT:
            for tm in THETA:
                configs.append((kind, pm, tm, "CORRECTED"))
    for pm in PHIDOT:
        for sg in SIGN:
            configs.append(("NITSM", pm, "REGULARISED", sg))
    n_rows = 0
    for kind, pm, tm, sg in configs:
        made = 0
        tries = 0
        while made < 12:
            tries += 1
            assert tries < 10000, (kind, pm, tm, sg)
            edge = made % 4  # 0: random; 1: e_eta = 0 on some axes; 2: tiny e_eta; 3: near-zero s_v (not PRINTED)
            inp = {
                "eta": rng.uniform(-30, 30, 3) * [1, 1, 0] + [0, 0, rng.uniform(-math.pi, math.pi)],
                "nu": rng.uniform(-1, 1, 3) * [1, 1, 0.05],
                "eta_d": rng.uniform(-30, 30, 3) * [1, 1, 0] + [0, 0, rng.uniform(-math.pi, math.pi)],
                "eta_d_dot": rng.uniform(-0.5, 0.5, 3) * [1, 1, 0.02],
                "eta_d_ddot": rng.uniform(-0.05, 0.05, 3) * [1, 1, 0.01],
                "s_do": rng.uniform(-0.01, 0.01, 3),
                "d_hat": rng.uniform(-5e4, 5e4, 3) * [1, 1, 10],
                "chi": rng.uniform(-0.5, 0.5, 3) * [1, 1, 0.1],
                "tau_T": rng.uniform(-2e5, 2e5, 3) * [1, 1, 20],
            }
            if edge == 1:
                mask = rng.integers(0, 2, 3).astype(bool)
                mask[rng.integers(0, 3)] = True
                inp["eta_d"] = np.where(mask, inp["eta"], inp["eta_d"])
            if edge == 2:
                axis = rng.integers(0, 3)
                inp["eta_d"][axis] = inp["eta"][axis] - 10.0 ** rng.uniform(-9, -4)
            inp = {k: f32(v) for k, v in inp.items()}
            st = {
                "int_sgn": f32(rng.uniform(-5, 5, 3)), "phi_prev": f32(rng.uniform(-1, 1, 3)),
                "phi_dot_filt": f32(rng.uniform(-0.1, 0.1, 3)), "have_prev": int(rng.integers(0, 2)),
                "tau_s": f32(rng.uniform(-1e5, 1e5, 3) * [1, 1, 10]), "nitsm_int": f32(rng.uniform(-1, 1, 3)),
            }
            dt = float(f32(0.1))
            inp["dt"] = dt
            if edge == 3 and kind != "NITSM" and tm != "PRINTED":
                # choose s_do so that s_v lands inside the Theta floor on one axis
                base = law_compute(g, st, kind, pm, tm, inp)
                axis = rng.integers(0, 3)
                inp["s_do"][axis] = float(f32(inp["s_do"][axis] - base["s_v"][axis]
                                              + 0.3 * g["theta_delta"][axis] * rng.uniform(-1, 1)))
            sig = law_compute(g, st, kind, pm, tm, inp)
            # keep rows away from the discontinuities the two builds may resolve differently
            e2 = wrap(inp["eta"][2] - inp["eta_d"][2])
            if abs(abs(e2) - math.pi) < 1e-2:
                continue
            if tm == "PRINTED" and kind != "NITSM" and np.min(np.abs(sig["s_v"])) < 5e-2:
                continue
            if tm == "REGULARISED" and kind != "NITSM" and np.min(np.abs(np.abs(sig["s_v"]) - g["theta_delta"])) \
                    < 1e-3 * g["theta_delta"].min():
                continue
            tau = sig["tau0"] + sig["tau1"]
            if np.min(np.abs(np.abs(tau) - g["tau_max"]) / g["tau_max"]) < 1e-3:
                continue
            if kind == "NITSM" and np.min(np.abs(sig["s_v"])) < 1e-3:
                continue
            if pm == "REGULARISED" and np.min(np.abs(np.abs(sig["e_eta"]) - g["phidot_delta"])) < 1e-6:
                continue
            st2, clamped = law_update(g, st, kind, pm, sg, sig, dt)
            row = [KIND[kind], PHIDOT[pm], THETA[tm], SIGN[sg], dt]
            row += [inp[n] for n in LAW_INPUTS] + [st["have_prev"]] + [st[n] for n in LAW_STATE]
            row += [sig[n] for n in LAW_SIG] + [float(sig["tau_clamped"]), float(sig["theta_reg"]),
                                                float(sig["phidot_reg"])]
            row += [st2[n] for n in LAW_STATE] + [float(clamped)]
            f.row(row)
            made += 1
            n_rows += 1
    return f.text()


def all_files() -> dict[str, str]:
    return {
        "sgnr.txt": gen_sgnr(),
        "wrap_pi.txt": gen_wrap(),
        "obs_smdo.txt": gen_obs("SMDO", M_PAPER, D_PAPER, [5.0e5, 5.0e5, 2.0e7], 300, "paper ship"),
        "obs_ado.txt": gen_obs("ADO", M_PAPER, D_PAPER, [5.0e5, 5.0e5, 2.0e7], 300, "paper ship"),
        "obs_ado_clamp.txt": gen_obs("ADO", M_GEN, D_PAPER, [2.0e3, 1.0e3, 5.0e4], 300,
                                     "non-diagonal M, L_hat clamp active"),
        "ads.txt": gen_ads(M_PAPER, [0.58, 0.45, 0.25], [2.0, 2.0, 0.2], 200, "paper ship and K_chi", 3),
        "ads_clamp.txt": gen_ads(M_GEN, [0.58, 0.45, 0.25], [0.02, 0.05, 0.002], 200,
                                 "non-diagonal M, small chi_max (clamp active)", 4),
        "law.txt": gen_law(),
    }


def parse(text: str) -> tuple[dict[str, np.ndarray], list[str], np.ndarray]:
    """Read a vector file (same rules as tests/c/vec_reader.c)."""
    params: dict[str, np.ndarray] = {}
    cols: list[str] = []
    rows = []
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("@"):
            name, *vals = line[1:].split()
            if name == "columns":
                cols = vals
            else:
                params[name] = np.array([float(v) for v in vals])
            continue
        rows.append([float(v) for v in line.split()])
    return params, cols, np.array(rows)


def check(directory: Path) -> int:
    bad = 0
    for name, text in all_files().items():
        path = directory / name
        if not path.exists():
            print(f"missing {path}: run make vectors")
            bad += 1
            continue
        p0, c0, r0 = parse(text)
        p1, c1, r1 = parse(path.read_text())
        same = c0 == c1 and r0.shape == r1.shape and p0.keys() == p1.keys()
        same = same and all(np.allclose(p0[k], p1[k], rtol=1e-12, atol=0) for k in p0)
        same = same and np.allclose(r0, r1, rtol=1e-9, atol=1e-12, equal_nan=False)
        print(f"{'ok  ' if same else 'DIFF'} {path}")
        bad += 0 if same else 1
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--out", type=Path, help="write the vector files into this directory")
    g.add_argument("--check", type=Path, help="compare the files in this directory with a fresh generation")
    args = ap.parse_args()
    if args.check:
        return check(args.check)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, text in all_files().items():
        (args.out / name).write_text(text)
        print(f"wrote {args.out / name} ({text.count(chr(10))} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
