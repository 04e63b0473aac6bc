#!/usr/bin/env python3
"""Independent numpy reference of the navigation estimator (firmware/core/dp_nav.h) and writer of its vectors.

    nav_ref.py --out tests/vectors        write tests/vectors/nav_*.txt
    nav_ref.py --check tests/vectors      regenerate in memory and compare numerically with the files
    nav_ref.py --analyse                  print the linear analysis of the default tuning (docs/nav.md)

Fossen and Strand's nonlinear passive observer (Automatica 35, 1999) with a second-order wave model per DOF (a
third state, the wave drive, for a velocity-aided DOF: D-NAV-14), an earth-fixed bias and the vessel's M, D,
driven by tau_T, discretised as dp_nav.h states (exact wave and bias
steps, forward-Euler kinematics and kinetics, injection as an Euler step of h = min(n, n_corr_max) dt at each
accepted sample). Written from the header's contract in float64 with scipy-free numpy (the wave step is checked
against a matrix exponential series here, not taken from the C). Inputs are rounded to float32 first, so the
float and the double builds see the same numbers (tests/ref/reference.py does the same).

Read by tests/c/test_nav.c (float and double builds) and tests/python/test_core_vectors.py (cffi, both).
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
reference = importlib.import_module("reference")

MEAS_POS, MEAS_HDG, MEAS_VEL = 1, 2, 4
FLAG_POS_STALE, FLAG_HDG_STALE, FLAG_OUTLIER, FLAG_INIT, FLAG_REACQ, FLAG_UPD_REJECTED = 1, 2, 4, 8, 16, 32
FLAG_VEL_AIDED, FLAG_VEL_OUTLIER = 64, 128
OK, ERR_NANINF, ERR_RANGE, ERR_STATE = 0, -2, -3, -6

M_PAPER = reference.M_PAPER
D_PAPER = reference.D_PAPER
M_GEN = reference.M_GEN

#: config/holdfast.toml [nav] defaults
DEFAULT = {
    "omega0_rad_s": [0.7, 0.7, 0.7], "lambda": [0.1, 0.1, 0.1], "zeta_n": [1.0, 1.0, 1.0],
    "omega_c_rad_s": [0.77, 0.77, 0.77], "T_b_s": [1000.0, 1000.0, 1000.0], "k3": [0.003, 0.003, 0.003],
    "k4": [0.1, 0.1, 0.1], "gate_pos_m": 5.0, "gate_pos_rate_m_s": 0.2, "gate_hdg_rad": 0.17453292519943295,
    "gate_hdg_rate_rad_s": 0.005, "reacq_n": 3, "stale_pos_s": 2.0, "stale_hdg_s": 1.0, "corr_dt_max_s": 0.5,
    "lag_max_s": 1.0, "explicit_gains": 0, "K11": [0.0, 0.0, 0.0], "K12": [0.0, 0.0, 0.0], "K2": [0.0, 0.0, 0.0],
}
#: explicit yaw gains of a steady-state Kalman design (tools/nav_gain_trial.py on seagoing-hs25-est-pid, T_a 20 s,
#: in dp_nav's units): the third vector file's
EXPLICIT_YAW = {"explicit_gains": 4, "K11": [0.0, 0.0, -4.754], "K12": [0.0, 0.0, 1.623], "K2": [0.0, 0.0, 3.008],
                "k3": [0.003, 0.003, 0.1101], "k4": [0.1, 0.1, 0.8492], "T_b_s": [1000.0, 1000.0, 20.0]}

#: velocity aiding in all three DOFs (D-NAV-14): the gains of scenarios/seagoing-hs25-est-dvl.toml
#: (tools/nav_vel_design.py on that scenario, T_b 1000 / 1000 / 200 s), the fifth vector file's
VEL_AIDED = {"vel_aid": 7, "vel_drive_rad_s": [1.3854, 1.3854, 1.3854], "T_b_s": [1000.0, 1000.0, 200.0], "L_p_xi1":
             [0.00932983, 0.00146151, -0.0174293], "L_p_xi2": [0.0082906, 0.00113211, 0.0226345], "L_p_xi3":
             [0.00152517, -0.000362885, 0.0108365], "L_p_eta": [0.0776352, 0.0503925, 0.0344804], "L_p_nu":
             [0.00500336, 0.00231232, 0.00630429], "L_p_b": [0.000189799, 7.0901e-05, 0.000585417], "L_v_xi1":
             [-0.569156, -0.544302, -0.654001], "L_v_xi2": [-0.0601639, -0.0862013, -0.187519], "L_v_xi3": [0.665546,
             0.518164, 0.56773], "L_v_eta": [0.159028, 0.200966, 0.286228], "L_v_nu": [0.0217146, 0.0319026,
             0.0649313], "L_v_b": [0.00147393, 0.00251935, 0.00731594], "gate_vel_m_s": 1.0, "gate_vel_rad_s": 0.05,
             "stale_vel_s": 1.05}

def f32(x):
    return reference.f32(x)


def wrap(x: float) -> float:
    return float(reference.wrap(x))


def expm(A: np.ndarray, dt: float) -> np.ndarray:
    """exp(A dt) by scaling and squaring of the Taylor series (independent of the closed form in dp_nav.c)."""
    X = A * dt
    s = max(0, int(math.ceil(math.log2(max(np.abs(X).max(), 1e-300)))) + 1)
    X = X / 2.0 ** s
    E = np.eye(A.shape[0])
    term = np.eye(A.shape[0])
    for k in range(1, 30):
        term = term @ X / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


@dataclass
class Nav:
    """The estimator of dp_nav.h, float64."""

    cfg: dict
    M: np.ndarray
    D: np.ndarray
    dt: float
    eta: np.ndarray = field(default_factory=lambda: np.zeros(3))
    nu: np.ndarray = field(default_factory=lambda: np.zeros(3))
    b: np.ndarray = field(default_factory=lambda: np.zeros(3))
    xi: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))   # xi1, xi2 and the wave drive xi3 (D-NAV-14)
    pos_n: int = 0
    hdg_n: int = 0
    pos_lag: float = 0.0
    hdg_lag: float = 0.0
    pos_run: int = 0
    hdg_run: int = 0
    pos_hold: float = 0.0   # the catch-up gate (dp_nav_t.gate_hold, D-NAV-13)
    hdg_hold: float = 0.0
    pos_init: bool = False
    hdg_init: bool = False
    pos_lock: bool = False
    hdg_lock: bool = False
    vel_n: int = -1         # periods since the last velocity sample used (-1: none yet)
    n: dict = field(default_factory=lambda: dict(pos_acc=0, pos_rej=0, hdg_acc=0, hdg_rej=0, ref_nan=0, ref_rng=0,
                                                 vel_acc=0, vel_rej=0))

    def __post_init__(self) -> None:
        c = self.cfg
        self.Minv = np.linalg.inv(self.M)
        mh = 0.5 * (self.M[0, 0] + self.M[1, 1])
        m = np.array([mh, mh, self.M[2, 2]])
        w0, lam, z, wc = (np.asarray(c[k], dtype=float) for k in ("omega0_rad_s", "lambda", "zeta_n",
                                                                   "omega_c_rad_s"))
        self.phi = [expm(np.array([[0.0, 1.0], [-w0[i] ** 2, -2.0 * lam[i] * w0[i]]]), self.dt) for i in range(3)]
        # passive gains (Fossen 2011, 11.4.2); a DOF of explicit_gains takes its K11, K12, K2 as configured
        self.K11 = -2.0 * (z - lam) * wc / w0
        self.K12 = 2.0 * w0 * (z - lam)
        self.K2 = wc.copy()
        self.explicit = int(c.get("explicit_gains", 0))
        for i in range(3):
            if self.explicit >> i & 1:
                self.K11[i], self.K12[i], self.K2[i] = (float(c[k][i]) for k in ("K11", "K12", "K2"))
        self.K3 = m * np.asarray(c["k3"], dtype=float)
        self.K4 = m * np.asarray(c["k4"], dtype=float)
        self.beta = np.exp(-self.dt / np.asarray(c["T_b_s"], dtype=float))
        self.n_corr = int(round(c["corr_dt_max_s"] / self.dt))
        # velocity aiding (D-NAV-14): an aided DOF's wave block is the 3 x 3 exp(A_w3 dt) with the drive state xi3,
        # here by the series (independent of dp_nav.c's closed form); its gains per sample, nu and b per unit mass
        self.vel = int(c.get("vel_aid", 0))
        self.phi3 = []
        self.Lp = np.zeros((3, 6))
        self.Lv = np.zeros((3, 6))
        self.vwc = np.zeros((3, 3))
        for i in range(3):
            if self.vel >> i & 1:
                a = float(c["vel_drive_rad_s"][i])
                A3 = np.array([[0.0, 1.0, 0.0], [-w0[i] ** 2, -2.0 * lam[i] * w0[i], 1.0], [0.0, 0.0, -a]])
                self.phi3.append(expm(A3, self.dt))
                self.vwc[i] = (-w0[i] ** 2, -2.0 * lam[i] * w0[i], 1.0)
                for k, L in (("p", self.Lp), ("v", self.Lv)):
                    L[i] = [float(c[f"L_{k}_{q}"][i]) for q in ("xi1", "xi2", "xi3", "eta", "nu", "b")]
                    L[i, 4:6] *= m[i]
            else:
                self.phi3.append(None)

    # ---- bookkeeping ----
    def age(self, kind: str) -> float:
        return (self.pos_n * self.dt + self.pos_lag) if kind == "pos" else (self.hdg_n * self.dt + self.hdg_lag)

    def flags_now(self) -> int:
        f = 0
        if not self.pos_init or self.age("pos") > self.cfg["stale_pos_s"]:
            f |= FLAG_POS_STALE
        if not self.hdg_init or self.age("hdg") > self.cfg["stale_hdg_s"]:
            f |= FLAG_HDG_STALE
        if not (self.pos_init and self.hdg_init):
            f |= FLAG_INIT
        return f

    def peek(self) -> dict:
        return dict(eta_hat=self.eta.copy(), nu_hat=self.nu.copy(), eta_wf=self.xi[:, 1].copy(), b_hat=self.b.copy(),
                    pos_age=self.age("pos"), hdg_age=self.age("hdg"), flags=self.flags_now())

    def check_meas(self, flags: int, eta, nu, pos_lag: float, hdg_lag: float) -> int:
        vals = []
        if flags & MEAS_POS:
            vals += [eta[0], eta[1], pos_lag]
        if flags & MEAS_HDG:
            vals += [eta[2], hdg_lag]
        if flags & MEAS_VEL:
            vals += list(nu)
        if not all(math.isfinite(v) for v in vals):
            return ERR_NANINF
        lmax = self.cfg["lag_max_s"]
        if flags & MEAS_POS:
            if abs(eta[0]) > 1e7 or abs(eta[1]) > 1e7 or not (0.0 <= pos_lag <= lmax):
                return ERR_RANGE
            if self.pos_init and self.pos_n > 0 and pos_lag >= self.age("pos"):
                return ERR_RANGE
        if flags & MEAS_HDG:
            if abs(eta[2]) > 1e5 or not (0.0 <= hdg_lag <= lmax):
                return ERR_RANGE
            if self.hdg_init and self.hdg_n > 0 and hdg_lag >= self.age("hdg"):
                return ERR_RANGE
        if flags & MEAS_VEL and (abs(nu[0]) > 100 or abs(nu[1]) > 100 or abs(nu[2]) > 10):
            return ERR_RANGE
        return OK

    def _init_pos(self, eta, lag) -> None:
        self.eta[0:2] = eta[0:2]
        self.xi[0:2, :] = 0.0
        self.pos_n, self.pos_lag, self.pos_run, self.pos_hold = 0, lag, 0, 0.0
        self.pos_init = self.pos_lock = True
        self.n["pos_acc"] += 1

    def _init_hdg(self, eta, lag) -> None:
        self.eta[2] = wrap(eta[2])
        self.xi[2, :] = 0.0
        self.hdg_n, self.hdg_lag, self.hdg_run, self.hdg_hold = 0, lag, 0, 0.0
        self.hdg_init = self.hdg_lock = True
        self.n["hdg_acc"] += 1

    def _gate(self, kind: str, innov2: float, flags_out: list) -> int:
        """0: not used; 1: used; 2: used, completes a re-acquisition (injection step dt)."""
        c = self.cfg
        if kind == "pos":
            g0, g = c["gate_pos_m"], c["gate_pos_m"] + c["gate_pos_rate_m_s"] * self.age("pos")
            stale = c["stale_pos_s"]
        else:
            g0, g = c["gate_hdg_rad"], c["gate_hdg_rad"] + c["gate_hdg_rate_rad_s"] * self.age("hdg")
            stale = c["stale_hdg_s"]
        hold = getattr(self, kind + "_hold")
        g += hold
        if not innov2 <= g * g:
            self.n[kind + "_rej"] += 1
            flags_out[0] |= FLAG_OUTLIER
            setattr(self, kind + "_lock", False)
            setattr(self, kind + "_run", 0)
            return 0
        if self.age(kind) > stale:
            setattr(self, kind + "_lock", False)
        if not getattr(self, kind + "_lock"):
            run = getattr(self, kind + "_run") + 1
            setattr(self, kind + "_run", run)
            if run < c["reacq_n"]:
                flags_out[0] |= FLAG_REACQ
                return 0
            setattr(self, kind + "_run", 0)
            setattr(self, kind + "_lock", True)
            self.n[kind + "_acc"] += 1
            # catch-up gate: a re-acquisition beyond the age-0 gate opens it at |y~|
            setattr(self, kind + "_hold", math.sqrt(innov2) if innov2 > g0 * g0 else 0.0)
            return 2
        self.n[kind + "_acc"] += 1
        # ... and each accepted sample keeps it open at its |y~| until one is inside the age-0 gate
        setattr(self, kind + "_hold", math.sqrt(innov2) if hold > 0.0 and innov2 > g0 * g0 else 0.0)
        return 1

    def step(self, flags: int, eta, nu, pos_lag: float, hdg_lag: float, tau) -> tuple[int, dict]:
        st = self.check_meas(flags, eta, nu, pos_lag, hdg_lag)
        if st == OK and not all(math.isfinite(t) for t in tau):
            st = ERR_NANINF
        if st != OK:
            self.n["ref_nan" if st == ERR_NANINF else "ref_rng"] += 1
            return st, self.peek()
        eta = np.asarray(eta, dtype=float)
        if not (self.pos_init and self.hdg_init):
            if flags & MEAS_POS:
                self._init_pos(eta, pos_lag)
            if flags & MEAS_HDG:
                self._init_hdg(eta, hdg_lag)
            if flags & MEAS_VEL:
                self.nu = np.asarray(nu, dtype=float).copy()
            out = self.peek()
            self.pos_n += 1
            self.hdg_n += 1
            return (OK if (self.pos_init and self.hdg_init) else ERR_STATE), out
        fo = [0]
        w = np.zeros(3)
        use_pos = use_hdg = 0
        et, nv, b, xi = self.eta.copy(), self.nu.copy(), self.b.copy(), self.xi.copy()
        # velocity aiding first (D-NAV-14): e_v = R(psi^) (nu_m - nu^) - v_wf (yaw: r_m - r^ - v_wf), gated
        vel_used = False
        R0 = reference.rot(et[2])  # R(psi^) of the prediction: every nu correction of this period is rotated by it
        if self.vel and flags & MEAS_VEL:
            R = R0
            ev = np.zeros(3)
            ev[0:2] = (R @ (np.asarray(nu, dtype=float) - nv))[0:2]
            ev[2] = float(nu[2]) - nv[2]
            ev -= np.sum(self.vwc * xi, axis=1)
            ok = 0
            if self.vel & 3 and ev[0] ** 2 + ev[1] ** 2 <= self.cfg["gate_vel_m_s"] ** 2:
                ok |= self.vel & 3
            if self.vel & 4 and ev[2] ** 2 <= self.cfg["gate_vel_rad_s"] ** 2:
                ok |= 4
            if ok != self.vel:
                self.n["vel_rej"] += 1
                fo[0] |= FLAG_VEL_OUTLIER
            if ok:
                self.n["vel_acc"] += 1
                vel_used = True
                g = np.array([ev[i] if ok >> i & 1 else 0.0 for i in range(3)])
                xi += self.Lv[:, 0:3] * g[:, None]
                et += self.Lv[:, 3] * g
                b += self.Lv[:, 5] * g
                nv = nv + self.Minv @ (R.T @ (self.Lv[:, 4] * g))
                et[2] = wrap(et[2])
        aided = 0
        if self.vel and (vel_used or (0 <= self.vel_n and self.vel_n * self.dt <= self.cfg["stale_vel_s"])):
            aided = self.vel
            fo[0] |= FLAG_VEL_AIDED
        e = np.zeros(2)
        e2 = 0.0
        if flags & MEAS_POS and self.pos_n > 0:
            e = eta[0:2] - (et[0:2] + xi[0:2, 1])
            use_pos = self._gate("pos", float(e @ e), fo)
            if use_pos:
                w[0:2] = min(1 if use_pos == 2 else self.pos_n, self.n_corr) * self.dt * e
        if flags & MEAS_HDG and self.hdg_n > 0:
            e2 = wrap(eta[2] - (et[2] + xi[2, 1]))
            use_hdg = self._gate("hdg", e2 * e2, fo)
            if use_hdg:
                w[2] = min(1 if use_hdg == 2 else self.hdg_n, self.n_corr) * self.dt * e2
        # a DOF with explicit (per-sample) gains injects with h = dt whatever the interval
        for i in range(3):
            if self.explicit >> i & 1 and (use_pos if i < 2 else use_hdg):
                w[i] = self.dt * (e[i] if i < 2 else e2)
        if use_pos or use_hdg:
            R = R0
            # an aided DOF takes L_p y~ (per sample), the others the injection of step 3
            y = np.array([e[0] if use_pos else 0.0, e[1] if use_pos else 0.0, e2 if use_hdg else 0.0])
            ad = np.array([aided >> i & 1 for i in range(3)], dtype=bool)
            w = np.where(ad, 0.0, w)
            ya = np.where(ad, y, 0.0)
            xi[:, 0] += self.K11 * w + self.Lp[:, 0] * ya
            xi[:, 1] += self.K12 * w + self.Lp[:, 1] * ya
            xi[:, 2] += self.Lp[:, 2] * ya
            et += self.K2 * w + self.Lp[:, 3] * ya
            b += self.K3 * w + self.Lp[:, 5] * ya
            # nu += M^-1 R^T(psi^) (K4 w + m L_p_nu y~)
            nv = nv + self.Minv @ (R.T @ (self.K4 * w + self.Lp[:, 4] * ya))
            et[2] = wrap(et[2])
        out = dict(eta_hat=et.copy(), nu_hat=nv.copy(), eta_wf=xi[:, 1].copy(), b_hat=b.copy())
        R = reference.rot(et[2])
        # nu+ = nu + dt M^-1 (tau - D nu + R^T b);  eta+ = eta + dt R nu;  xi+ = Phi xi;  b+ = beta b
        nv_n = nv + self.dt * (self.Minv @ (np.asarray(tau, dtype=float) - self.D @ nv + R.T @ b))
        et_n = et + self.dt * (R @ nv)
        et_n[2] = wrap(et_n[2])
        for i in range(3):
            if self.phi3[i] is None:
                xi[i, 0:2] = self.phi[i] @ xi[i, 0:2]
                xi[i, 2] = 0.0
            else:
                xi[i] = self.phi3[i] @ xi[i]
        b = self.beta * b
        self.eta, self.nu, self.b, self.xi = et_n, nv_n, b, xi
        if use_pos:
            self.pos_n, self.pos_lag = 0, pos_lag
        if use_hdg:
            self.hdg_n, self.hdg_lag = 0, hdg_lag
        if vel_used:
            self.vel_n = 0
        out["pos_age"], out["hdg_age"] = self.age("pos"), self.age("hdg")
        f = fo[0]
        if out["pos_age"] > self.cfg["stale_pos_s"]:
            f |= FLAG_POS_STALE
        if out["hdg_age"] > self.cfg["stale_hdg_s"]:
            f |= FLAG_HDG_STALE
        out["flags"] = f
        self.pos_n += 1
        self.hdg_n += 1
        if self.vel_n >= 0:
            self.vel_n += 1
        return OK, out


# ------------------------------------------------------------------------------------------------------------------
# linear analysis (docs/nav.md)
# ------------------------------------------------------------------------------------------------------------------
def loop_matrix(cfg: dict, M, D, dt: float, n: int) -> np.ndarray:
    """The full estimator linearised at psi = 0 (15 states: xi 6, eta 3, nu 3, b 3), tau_T = 0, over one position
    sample interval of n periods with a heading sample every period (a 10 Hz gyro): the map from just before one
    position sample to just before the next, [A (I - dt K_h C_h)]^(m - 1) A (I - h K_p C_p - dt K_h C_h) with
    m = n, h = min(n, n_corr) dt while n dt <= stale_pos_s (h = dt for a position DOF with explicit gains);
    beyond it every sample arrives stale and only every reacq_n-th is used, with the one-period step of a
    re-acquisition: m = n reacq_n, h = dt (dp_nav.h step 2)."""
    nav = Nav(cfg, np.asarray(M, float), np.asarray(D, float), dt)
    A = np.zeros((15, 15))
    for i in range(3):
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = nav.phi[i]
    A[6:9, 6:9] = np.eye(3)
    A[6:9, 9:12] = dt * np.eye(3)
    A[9:12, 9:12] = np.eye(3) - dt * nav.Minv @ nav.D
    A[9:12, 12:15] = dt * nav.Minv
    A[12:15, 12:15] = np.diag(nav.beta)
    C = np.zeros((3, 15))
    for i in range(3):
        C[i, 2 * i + 1] = 1.0
        C[i, 6 + i] = 1.0
    K = np.zeros((15, 3))
    for i in range(3):
        K[2 * i, i] = nav.K11[i]
        K[2 * i + 1, i] = nav.K12[i]
    K[6:9, :] = np.diag(nav.K2)
    K[9:12, :] = nav.Minv @ np.diag(nav.K4)
    K[12:15, :] = np.diag(nav.K3)
    KhCh = K[:, 2:3] @ C[2:3]
    if n * dt > cfg["stale_pos_s"]:
        m, h = n * int(cfg["reacq_n"]), dt
    else:
        m, h = n, min(n, nav.n_corr) * dt
    # a position DOF with explicit (per-sample) gains injects with h = dt whatever the interval (D-NAV-12)
    hp = np.diag([dt if nav.explicit >> i & 1 else h for i in range(2)])
    step_h = A @ (np.eye(15) - dt * KhCh)
    return np.linalg.matrix_power(step_h, m - 1) @ A @ (np.eye(15) - K[:, 0:2] @ hp @ C[0:2] - dt * KhCh)


def lf_response(cfg: dict, M, D, dt: float, omegas: np.ndarray, dof: int = 0, every: int = 1) -> np.ndarray:
    """|eta_hat_dof / y_dof|(omega): steady-state amplitude ratio of the estimator (this class, tau_T = 0) for a
    unit sinusoid in one DOF, samples every `every` periods; least-squares fit over the last 200 s of 1000 s."""
    out = []
    amp = 0.01 if dof == 2 else 1.0  # inside the gates (a unit heading sinusoid would be gated out)
    for w in omegas:
        nav = Nav(cfg, np.asarray(M, float), np.asarray(D, float), dt)
        n = int(round(1000.0 / dt))
        t = np.arange(n) * dt
        est = np.zeros(n)
        for k in range(n):
            y = np.zeros(3)
            y[dof] = amp * math.sin(w * t[k])
            flags = (MEAS_POS | MEAS_HDG) if k % every == 0 else 0
            _, o = nav.step(flags, y, np.zeros(3), 0.0, 0.0, np.zeros(3))
            est[k] = o["eta_hat"][dof] / amp
        sel = t >= 800.0
        X = np.stack([np.sin(w * t[sel]), np.cos(w * t[sel]), np.ones(sel.sum())], axis=1)
        coef, *_ = np.linalg.lstsq(X, est[sel], rcond=None)
        out.append(math.hypot(coef[0], coef[1]))
    return np.array(out)


def analyse(cfg: dict | None = None, dt: float = 0.1) -> dict:
    cfg = cfg or DEFAULT
    rho = [max(abs(np.linalg.eigvals(loop_matrix(cfg, M_PAPER, D_PAPER, dt, n)))) for n in range(1, 65)]
    n_stale = int(cfg["stale_pos_s"] / dt + 1e-9)
    w = np.array([0.05, 0.1, 0.2, 0.35, 0.5, 0.7, 1.0, 1.4, 2.0])
    return {"spectral_radius_max": max(rho[:n_stale]), "worst_n": int(np.argmax(rho[:n_stale])) + 1,
            "spectral_radius_stale_max": max(rho[n_stale:]), "rho": rho, "omegas": w,
            "lf_gain_x": lf_response(cfg, M_PAPER, D_PAPER, dt, w, 0),
            "lf_gain_psi": lf_response(cfg, M_PAPER, D_PAPER, dt, w, 2)}


# ------------------------------------------------------------------------------------------------------------------
# vector files
# ------------------------------------------------------------------------------------------------------------------
IN_COLS = ["flags", "y0", "y1", "y2", "pos_lag", "hdg_lag", "tau_T0", "tau_T1", "tau_T2"]
VEL_COLS = reference.v3("nu") + ["n_vel_acc", "n_vel_rej"]
OUT_COLS = (["status"] + reference.v3("eta_hat") + reference.v3("nu_hat") + reference.v3("eta_wf")
            + reference.v3("b_hat") + ["pos_age", "hdg_age", "out_flags", "n_pos_acc", "n_pos_rej", "n_hdg_acc",
                                       "n_hdg_rej", "n_ref_nan", "n_ref_rng"])


def truth(t: np.ndarray, psi0: float, seed: int, rates: bool = False):
    """A slowly moving LF pose plus first-order wave motion (a few components near 0.7 rad/s); with rates, also
    the hull's total body velocity [u, v, r] (what a Doppler log and a rate gyro measure)."""
    rng = np.random.default_rng(seed)
    lf = np.stack([10.0 + 2.0 * np.sin(0.01 * t), -5.0 + 1.5 * np.sin(0.013 * t + 1.0), psi0 + 0.02 * t], axis=1)
    dlf = np.stack([0.02 * np.cos(0.01 * t), 0.0195 * np.cos(0.013 * t + 1.0), 0.02 + 0.0 * t], axis=1)
    wf = np.zeros_like(lf)
    dwf = np.zeros_like(lf)
    for w in (0.55, 0.7, 0.85, 1.0):
        a = rng.uniform(0.05, 0.15, 3) * np.array([1.0, 1.0, 0.01])
        ph = rng.uniform(0.0, 2 * np.pi, 3)
        wf += a * np.sin(w * t[:, None] + ph)
        dwf += a * w * np.cos(w * t[:, None] + ph)
    if not rates:
        return lf, wf
    d = dlf + dwf
    psi = lf[:, 2] + wf[:, 2]
    c, s_ = np.cos(psi), np.sin(psi)
    body = np.stack([c * d[:, 0] + s_ * d[:, 1], -s_ * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)
    return lf, wf, body


def gen_seq(M, D, title: str, seed: int, steps: int, psi0: float, events: bool, over: dict | None = None,
            catch_up: bool = False, vel: bool = False) -> str:
    dt = 0.1
    # what both builds read; staleness limits off the multiples of dt so that no flag sits on a rounding boundary
    cfg = {k: (int(v) if k in ("reacq_n", "explicit_gains", "vel_aid") else f32(v))
           for k, v in {**DEFAULT, "stale_pos_s": 2.05, "stale_hdg_s": 1.05, **(over or {})}.items()}
    nav = Nav(cfg, np.asarray(M, float), np.asarray(D, float), dt)
    t = np.arange(steps) * dt
    if vel:
        lf, wf, body = truth(t, psi0, seed, rates=True)
    else:
        lf, wf = truth(t, psi0, seed)
    rng = np.random.default_rng(seed + 100)
    vf = reference.VecFile(f"navigation estimator (dp_nav.h), {title}")
    vf.lines[1] = "# generated by tests/ref/nav_ref.py (make vectors): do not edit"
    vf.param("dt", [dt])
    vf.param("M", np.asarray(M).ravel())
    vf.param("D", np.asarray(D).ravel())
    for k, v in cfg.items():
        vf.param(k, f32(v))
    vf.columns(IN_COLS + OUT_COLS + (VEL_COLS if vel else []))
    for k in range(steps):
        flags = MEAS_HDG
        if k % 2 == 0:
            flags |= MEAS_POS  # 5 Hz GNSS, 10 Hz gyro
        y = lf[k] + wf[k] + rng.normal(0.0, [0.1, 0.1, 0.0005])
        pos_lag, hdg_lag = 0.2, 0.0
        if events:
            if k == 150:
                y = y + np.array([50.0, 0.0, 0.0])          # a single 50 m GNSS outlier
            if 300 <= k < 320:
                y = y + np.array([0.0, 40.0, 0.0])          # a 2 s jump (10 samples)
            if 400 <= k < 500:
                flags &= ~MEAS_POS                          # a 10 s GNSS dropout
            if k == 550:
                y = y + np.array([0.0, 0.0, 1.0])           # a heading outlier (57 deg)
            if k == 560:
                pos_lag = 0.7                               # out of order (older than the last fix): refused
            if k == 570:
                hdg_lag = 1.5                               # older than lag_max_s: refused
        if catch_up:
            if 200 <= k < 400:
                flags &= ~MEAS_POS                          # a 20 s GNSS dropout ...
            if k >= 400:
                y = y + np.array([8.5, 0.0, 0.0])           # ... after which the fixes are 8.5 m off (inside the
                #                                             gate grown in the gap, outside its age-0 size: without
                #                                             the catch-up gate every later fix is rejected)
            if 600 <= k < 700:
                flags &= ~MEAS_HDG                          # a 10 s gyro gap ...
            if k >= 700:
                y = y + np.array([0.0, 0.0, 0.22])          # ... after which the gyro is 12.6 deg off
        nu = np.zeros(3)
        if vel:
            # a 5 Hz Doppler log and rate gyro (0.02 m/s, 0.0002 rad/s), events (D-NAV-14): a 3 m/s spike at
            # 20 s (rejected), a 10 s dropout from 40 s (the aided DOFs fall back), a NaN sample at 60 s (refused),
            # a yaw-rate spike at 65 s (its part rejected, the horizontal part used)
            if k % 2 == 0 and not 400 <= k < 500:
                flags |= MEAS_VEL
            nu = body[k] + rng.normal(0.0, [0.02, 0.02, 0.0002])
            if k == 200:
                nu = nu + np.array([3.0, 0.0, 0.0])
            if k == 600:
                nu = nu + np.array([math.nan, 0.0, 0.0])
            if k == 650:
                nu = nu + np.array([0.0, 0.0, 0.2])
            nu = f32(nu)
        y[2] = wrap(y[2])                                   # the gyro reports [-pi, pi)
        y = f32(y)
        tau = f32(np.array([2.0e4 * math.sin(0.05 * k * dt), -1.0e4, 5.0e4 * math.cos(0.03 * k * dt)]))
        pl, hl = float(f32(pos_lag)), float(f32(hdg_lag))
        st, out = nav.step(flags, y, nu, pl, hl, tau)
        n = nav.n
        vf.row([flags, y, pl, hl, tau, st, out["eta_hat"], out["nu_hat"], out["eta_wf"], out["b_hat"],
                out["pos_age"], out["hdg_age"], out["flags"], n["pos_acc"], n["pos_rej"], n["hdg_acc"], n["hdg_rej"],
                n["ref_nan"], n["ref_rng"]] + ([nu, n["vel_acc"], n["vel_rej"]] if vel else []))
    return vf.text()


def all_files() -> dict[str, str]:
    return {
        "nav_seq.txt": gen_seq(M_PAPER, D_PAPER, "paper ship, heading through +-pi, outlier, jump, dropout, refusals",
                               11, 800, 3.0, True),
        "nav_gen.txt": gen_seq(M_GEN, D_PAPER, "non-diagonal M, no events", 12, 400, -0.5, False),
        "nav_explicit.txt": gen_seq(M_PAPER, D_PAPER, "paper ship, explicit (Kalman-designed) yaw gains, events",
                                    13, 800, 3.0, True, EXPLICIT_YAW),
        "nav_catchup.txt": gen_seq(M_PAPER, D_PAPER, "paper ship, the catch-up gate: the fixes back 8.5 m and the "
                                   "gyro 12.6 deg off after gaps", 14, 900, 1.0, False,
                                   catch_up=True),
        "nav_vel.txt": gen_seq(M_PAPER, D_PAPER, "paper ship, velocity aiding in all three DOFs (D-NAV-14), GNSS and "
                               "log events", 15, 800, 3.0, True, VEL_AIDED, vel=True),
    }


def check(directory: Path) -> int:
    bad = 0
    for name, text in all_files().items():
        path = directory / name
        if not path.exists():
            print(f"missing {path}: run make vectors")
            bad += 1
            continue
        p0, c0, r0 = reference.parse(text)
        p1, c1, r1 = reference.parse(path.read_text())
        same = c0 == c1 and r0.shape == r1.shape and p0.keys() == p1.keys()
        same = same and all(np.allclose(p0[k], p1[k], rtol=1e-12, atol=0) for k in p0)
        same = same and np.allclose(r0, r1, rtol=1e-9, atol=1e-12, equal_nan=True)
        print(f"{'ok  ' if same else 'DIFF'} {path}")
        bad += 0 if same else 1
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--out", type=Path)
    g.add_argument("--check", type=Path)
    g.add_argument("--analyse", action="store_true")
    args = ap.parse_args()
    if args.analyse:
        a = analyse()
        print(f"largest spectral radius, position every n periods, heading every period, n dt <= stale_pos_s: "
              f"{a['spectral_radius_max']:.6f} (n = {a['worst_n']}); stale intervals up to 64 periods: "
              f"{a['spectral_radius_stale_max']:.6f}")
        for w, gx, gp in zip(a["omegas"], a["lf_gain_x"], a["lf_gain_psi"], strict=True):
            print(f"omega {w:5.2f} rad/s: |eta_hat/y| north {gx:.3f}, heading {gp:.3f}")
        return 0
    if args.check:
        return check(args.check)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, text in all_files().items():
        (args.out / name).write_text(text)
        print(f"wrote {args.out / name} ({text.count(chr(10))} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
