"""Allocator (dp_alloc.c) test support, shared by the ``test_alloc_*.py`` files and ``tools/alloc_bench.py``.

Configuration and random/adversarial case generation, reading the allocator's QP into numpy, an independent
solve with qpsolvers, an independent numpy statement of every per-step limit of eq. (44), and the comparison
with scipy SLSQP on the nonlinear problem (eqs. 42-44; test_alloc_slsqp.py states the bound it asserts). Nothing
here calls back into the firmware except to build or solve; the limits are re-derived from the configuration,
not read from the QP. Not a test module: pytest collects nothing here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
from holdfast_sil import config as hf_config
from holdfast_sil.angles import wrap_pi

DP_OK, DP_ERR_INVAL, DP_ERR_NANINF = 0, -1, -2
FLAG_CAP, FLAG_SINGULAR, FLAG_NO_THR = 1, 2, 4  # dp_alloc_info_t.flags (DP_ALLOC_FLAG_*)
N_THR_MAX, N_SECTOR_MAX, ITER_MAX = 8, 2, 64
TWO_PI = 2.0 * math.pi
DEG = math.pi / 180.0
REPO = Path(__file__).resolve().parents[2]


def dtype_of(core: ModuleType) -> type:
    return np.float64 if core.ffi.sizeof("dp_real_t") == 8 else np.float32


def angle_tol(core: ModuleType) -> float:
    """Angles live in [-pi, pi): a wrap costs up to a few ulp(pi) of the variant's type."""
    return 1e-12 if dtype_of(core) is np.float64 else 4.0 * float(np.spacing(np.float32(math.pi)))


# ---- configuration ------------------------------------------------------------------------------------------------

#: thruster kinds in C enum order (dp_thr_kind_t, D-ALLOC-10)
THR_KINDS = ("AZIMUTH", "AZIMUTH_REV", "TUNNEL")

#: scalar fields of the bias / hold / power cost (D-ALLOC-9); alpha_bias_rad is per thruster
BIAS_KEYS = ("f_bias_N", "U_bias", "bias_util_on", "bias_util_off", "Q_pow", "T_hold_s")

def reference_cfg() -> dict[str, Any]:
    """The reference ship's allocator configuration (config/holdfast.toml, derived fields added)."""
    return hf_config.load(REPO / "config" / "holdfast.toml")["alloc"]


def fill_cfg(core: ModuleType, d: dict[str, Any]) -> Any:
    """A new dp_alloc_cfg_t * filled from a dict shaped like config/holdfast.toml's [alloc] table."""
    cfg = core.ffi.new("dp_alloc_cfg_t *")
    cfg.n_thr = d["n_thr"]
    cfg.dt_s = d["dt_s"]
    cfg.f_ref_N = d["f_ref_N"]
    cfg.l_ref_m = d["l_ref_m"]
    cfg.max_iter = d["max_iter"]
    cfg.f_turn_N = d["f_turn_N"]
    # thrust bias, azimuth hold and power cost (D-ALLOC-9); absent = the paper profile
    for k in BIAS_KEYS:
        setattr(cfg, k, d.get(k, 0.0))
    for j in range(3):
        cfg.W[j] = d["W"][j]
    for i, t in enumerate(d["thr"]):
        cfg.Q[i] = d["Q"][i]
        cfg.U[i] = d["U"][i]
        cfg.alpha_bias_rad[i] = d.get("alpha_bias_rad", [0.0] * N_THR_MAX)[i]
        c = cfg.thr[i]
        for k in ("x_m", "y_m", "f_min_N", "f_max_N", "df_up_N_s", "df_dn_N_s", "dalpha_max_rad_s"):
            setattr(c, k, t[k])
        # thruster kind (D-ALLOC-10): absent = the paper's unidirectional azimuth
        kind = t.get("kind", "AZIMUTH")
        c.kind = THR_KINDS.index(kind) if isinstance(kind, str) else int(kind)
        c.alpha_fixed_rad = t.get("alpha_fixed_rad", 0.0)
        c.n_sectors = len(t["sectors"])
        for k, s in enumerate(t["sectors"]):
            c.sectors[k].lo_rad = s["lo_rad"]
            c.sectors[k].hi_rad = s["hi_rad"]
    return cfg


#: dp_alloc.c DP_ALLOC_KAPPA_GUARD: init refuses a configuration whose conditioning bound exceeds it
KAPPA_GUARD = 0.25


def conditioning_bound(d: dict[str, Any], eps: float) -> float:
    """Init's conditioning guard (D-ALLOC-5), restated in numpy: kappa_bound(H) * 2 n eps with kappa_bound =
    (max(Q, U) + max(W) ||A||_F^2) / min(Q, U) and ||A||_F^2 <= sum_i (1 + (f_max_i / f_ref)^2)(1 + r_i^2 / l_ref^2).
    With the D-ALLOC-9 terms the largest diagonal is max(Q + 0.75 Q_pow / sqrt(0.01), U + U_bias) and f_max_i is
    max(f_max_i, -f_min_i) (reverse thrust, D-ALLOC-10). Init refuses the configuration (DP_ERR_INVAL) when this
    exceeds KAPPA_GUARD."""
    qu = list(d["Q"]) + list(d["U"])
    n = d["n_thr"]
    qpow, ubias = d.get("Q_pow", 0.0), d.get("U_bias", 0.0)
    dmax = max(max(d["Q"][i] + 0.75 * qpow / math.sqrt(0.01), d["U"][i] + ubias) for i in range(n))
    af2 = sum((1.0 + (max(t["f_max_N"], -t["f_min_N"]) / d["f_ref_N"]) ** 2)
              * (1.0 + (t["x_m"] ** 2 + t["y_m"] ** 2) / d["l_ref_m"] ** 2)
              for t in d["thr"])
    kappa = (dmax + max(d["W"]) * af2) / min(qu)
    return kappa * 2.0 * d["n_thr"] * eps


def new_alloc(core: ModuleType, d: dict[str, Any], f0: Any = None, alpha0: Any = None) -> tuple[Any, int]:
    """dp_alloc_init on a fresh dp_alloc_t; returns (state, status)."""
    ffi, lib = core.ffi, core.lib
    a = ffi.new("dp_alloc_t *")
    cf = ffi.new("dp_real_t[]", list(map(float, f0))) if f0 is not None else ffi.NULL
    ca = ffi.new("dp_real_t[]", list(map(float, alpha0))) if alpha0 is not None else ffi.NULL
    st = lib.dp_alloc_init(a, fill_cfg(core, d), cf, ca)
    return a, st


@dataclass
class Step:
    """One call's result, as numpy arrays in the variant's dtype."""

    status: int
    f: np.ndarray
    alpha: np.ndarray
    iterations: int
    converged: int
    cost: float
    tau_achieved: np.ndarray
    residual: np.ndarray
    flags: int = 0


def solve(core: ModuleType, a: Any, tau: Any, mask: int) -> Step:
    ffi, lib = core.ffi, core.lib
    n = a.cfg.n_thr
    f = ffi.new("dp_real_t[]", N_THR_MAX)
    al = ffi.new("dp_real_t[]", N_THR_MAX)
    info = ffi.new("dp_alloc_info_t *")
    t = ffi.new("dp_real_t[3]", [float(x) for x in tau])
    st = lib.dp_alloc_solve(a, t, mask, f, al, info)
    dt = dtype_of(core)
    return Step(st, np.array([f[i] for i in range(n)], dtype=dt), np.array([al[i] for i in range(n)], dtype=dt),
                info.iterations, info.converged, float(info.cost), np.array(list(info.tau_achieved)),
                np.array(list(info.residual)), int(info.flags))


def state_arrays(core: ModuleType, a: Any) -> tuple[np.ndarray, np.ndarray]:
    n = a.cfg.n_thr
    dt = dtype_of(core)
    return (np.array([a.f_prev_N[i] for i in range(n)], dtype=dt),
            np.array([a.alpha_prev_rad[i] for i in range(n)], dtype=dt))


# ---- QP as numpy --------------------------------------------------------------------------------------------------


@dataclass
class QP:
    H: np.ndarray
    g: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    A: np.ndarray
    tau_s: np.ndarray
    c0: float

    def cost(self, z: np.ndarray) -> float:
        z = np.asarray(z, dtype=np.float64)
        return float(0.5 * z @ self.H @ z + self.g @ z + self.c0)


def read_qp(a: Any) -> QP:
    q = a.qp.box
    n = q.n
    return QP(np.array([[q.H[i][j] for j in range(n)] for i in range(n)], dtype=np.float64),
              np.array([q.g[i] for i in range(n)], dtype=np.float64),
              np.array([q.lb[i] for i in range(n)], dtype=np.float64),
              np.array([q.ub[i] for i in range(n)], dtype=np.float64),
              np.array([[a.qp.A[r][i] for i in range(n)] for r in range(3)], dtype=np.float64),
              np.array([a.qp.tau_s[r] for r in range(3)], dtype=np.float64), float(a.qp.c0))


def ref_solve(qp: QP, solver: str = "daqp") -> np.ndarray:
    """Independent solve of the same box QP (qpsolvers: daqp or quadprog)."""
    import qpsolvers

    H = 0.5 * (qp.H + qp.H.T)
    fixed = ~(qp.lb < qp.ub)
    if solver == "quadprog" and fixed.any():
        # quadprog wants lb < ub strictly: substitute the fixed variables
        free = ~fixed
        zf = qp.lb.copy()
        g = qp.g[free] + H[np.ix_(free, fixed)] @ zf[fixed]
        x = qpsolvers.solve_qp(H[np.ix_(free, free)], g, lb=qp.lb[free], ub=qp.ub[free], solver="quadprog") \
            if free.any() else np.zeros(0)
        assert x is not None
        zf[free] = x
        return zf
    x = qpsolvers.solve_qp(H, qp.g, lb=qp.lb, ub=qp.ub, solver=solver)
    assert x is not None, f"{solver} failed"
    return np.clip(x, qp.lb, qp.ub)


def z_of(a: Any) -> np.ndarray:
    """The allocator's QP solution of the last successful solve (z_prev)."""
    return np.array([a.z_prev[i] for i in range(a.qp.box.n)], dtype=np.float64)


# ---- random and adversarial cases -----------------------------------------------------------------------------------


def sectors_overlap(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Two ccw arcs overlap iff one starts strictly inside the other (or both start at the same angle)."""
    return (b[0] - a[0]) % TWO_PI < (a[1] - a[0]) % TWO_PI or (a[0] - b[0]) % TWO_PI < (b[1] - b[0]) % TWO_PI


def random_cfg(rng: np.random.Generator, n_thr: int, sectors: bool = True) -> dict[str, Any]:
    """Random geometry and limits; weights in ranges that pass init's float conditioning guard."""
    thr = []
    for _ in range(n_thr):
        fmax = float(rng.uniform(10e3, 100e3))
        fmin = 0.0 if rng.random() < 0.7 else float(rng.uniform(0.0, 0.1) * fmax)
        secs = []
        if sectors and rng.random() < 0.4:
            for _k in range(int(rng.integers(1, N_SECTOR_MAX + 1))):
                lo = float(rng.uniform(-math.pi, math.pi))
                hi = float(wrap_pi(lo + rng.uniform(10, 60) * DEG))
                if not any(sectors_overlap((lo, hi), (s["lo_rad"], s["hi_rad"])) for s in secs):
                    secs.append({"lo_rad": lo, "hi_rad": hi})
        thr.append({"x_m": float(rng.uniform(-40, 40)), "y_m": float(rng.uniform(-15, 15)), "f_min_N": fmin,
                    "f_max_N": fmax, "df_up_N_s": float(rng.uniform(2e3, 50e3)),
                    "df_dn_N_s": float(rng.uniform(2e3, 50e3)),
                    "dalpha_max_rad_s": float(rng.uniform(2, 30) * DEG), "sectors": secs})
    fmax_all = max(t["f_max_N"] for t in thr)
    rmax = max(math.hypot(t["x_m"], t["y_m"]) for t in thr)
    return {"n_thr": n_thr, "thr": thr, "dt_s": float(rng.choice([0.05, 0.1, 0.2, 0.5])), "f_ref_N": fmax_all,
            "l_ref_m": max(rmax, 1.0), "Q": [float(rng.uniform(1, 5)) for _ in range(n_thr)],
            "U": [float(rng.uniform(1, 50)) for _ in range(n_thr)],
            "W": [float(rng.uniform(1e2, 2e3)) for _ in range(3)], "max_iter": ITER_MAX,
            "f_turn_N": float(rng.uniform(0.0, 0.03) * min(t["f_max_N"] for t in thr))}


def add_bias(rng: np.random.Generator, cfg: dict[str, Any]) -> dict[str, Any]:
    """cfg with a random thrust bias, azimuth pull (fixed pattern or hold), schedule and power weight (D-ALLOC-9),
    in ranges that pass init (each term off in about a quarter of the cases)."""
    n = cfg["n_thr"]
    on = float(rng.uniform(0.0, 1.0))
    fmin_max = min(t["f_max_N"] for t in cfg["thr"])
    cfg = dict(cfg)
    cfg.update({"f_bias_N": float(rng.uniform(0.0, 0.4) * fmin_max) if rng.random() < 0.75 else 0.0,
                "U_bias": float(rng.uniform(1.0, 300.0)) if rng.random() < 0.75 else 0.0,
                "alpha_bias_rad": [float(x) for x in rng.uniform(-math.pi, math.pi, n)] + [0.0] * (N_THR_MAX - n),
                "bias_util_on": on, "bias_util_off": on + float(rng.uniform(0.05, 1.0)),
                "Q_pow": float(rng.uniform(0.0, 5.0)) if rng.random() < 0.75 else 0.0,
                "T_hold_s": float(rng.uniform(cfg["dt_s"], 300.0)) if rng.random() < 0.5 else 0.0})
    return cfg


def add_kinds(rng: np.random.Generator, cfg: dict[str, Any]) -> dict[str, Any]:
    """cfg with random thruster kinds (D-ALLOC-10): about a third each unidirectional azimuth, reversible azimuth
    (reverse limit 30-100 % of f_max) and tunnel (fixed direction, no sectors)."""
    cfg = dict(cfg)
    thr = []
    for t in cfg["thr"]:
        t = dict(t)
        k = THR_KINDS[int(rng.integers(0, 3))]
        t["kind"] = k
        if k != "AZIMUTH":
            t["f_min_N"] = -float(rng.uniform(0.3, 1.0)) * t["f_max_N"]
        if k == "TUNNEL":
            t["sectors"] = []
            t["alpha_fixed_rad"] = float(rng.choice([math.pi / 2, -math.pi / 2, rng.uniform(-math.pi, math.pi)]))
        thr.append(t)
    cfg["thr"] = thr
    return cfg


KINDS = ("random", "saturated", "outside", "zero_demand", "zero_thrust", "failed", "single_axis", "in_sector")


@dataclass
class Case:
    cfg: dict[str, Any]
    f0: np.ndarray
    alpha0: np.ndarray
    mask: int
    tau: np.ndarray
    kind: str
    pre: list[tuple[np.ndarray, int]] = field(default_factory=list)  # steps run before the checked one


def capacity(cfg: dict[str, Any]) -> np.ndarray:
    fsum = sum(t["f_max_N"] for t in cfg["thr"])
    msum = sum(t["f_max_N"] * math.hypot(t["x_m"], t["y_m"]) for t in cfg["thr"])
    return np.array([fsum, fsum, max(msum, 1.0)])


def random_case(rng: np.random.Generator, kind: str | None = None, n_thr: int | None = None,
                cfg: dict[str, Any] | None = None) -> Case:
    kind = kind or str(rng.choice(KINDS))
    n = n_thr or int(rng.integers(1, N_THR_MAX + 1))
    cfg = cfg or random_cfg(rng, n)
    n = cfg["n_thr"]
    fmin = np.array([t["f_min_N"] for t in cfg["thr"]])
    fmax = np.array([t["f_max_N"] for t in cfg["thr"]])
    f0 = rng.uniform(fmin, fmax) * (rng.random(n) < 0.8)
    f0 = np.maximum(f0, fmin)
    alpha0 = rng.uniform(-math.pi, math.pi, n)
    mask = (1 << n) - 1
    cap = capacity(cfg)
    tau = rng.uniform(-0.4, 0.4, 3) * cap
    if kind == "saturated":
        tau = rng.uniform(-1.0, 1.0, 3) * cap * 1.5
    elif kind == "outside":
        tau = rng.normal(size=3) * cap * 10.0
    elif kind == "zero_demand":
        tau = np.zeros(3)
    elif kind == "zero_thrust":
        f0 = fmin.copy()
    elif kind == "failed":
        mask = int(rng.integers(0, 1 << n))
        if mask == 0:
            mask = 1 << int(rng.integers(0, n))
    elif kind == "in_sector":
        for i, t in enumerate(cfg["thr"]):
            if t["sectors"]:
                sec = t["sectors"][int(rng.integers(0, len(t["sectors"])))]
                w = (sec["hi_rad"] - sec["lo_rad"]) % TWO_PI
                alpha0[i] = float(wrap_pi(sec["lo_rad"] + rng.uniform(0.01, 0.99) * w))
    elif kind == "single_axis":
        tau = np.zeros(3)
        tau[int(rng.integers(0, 3))] = rng.uniform(-1.2, 1.2) * cap[0]
    pre: list[tuple[np.ndarray, int]] = []
    if rng.random() < 0.15:
        # a thruster that was unavailable for one step returns (f0 = 0, possibly below f_min)
        drop = int(rng.integers(0, n))
        pre.append((rng.uniform(-0.3, 0.3, 3) * cap, mask & ~(1 << drop)))
    return Case(cfg, f0, alpha0, mask, tau, kind, pre)


def run_case(core: ModuleType, c: Case) -> tuple[Any, Step, np.ndarray, np.ndarray]:
    """Init at (f0, alpha0), run the pre-steps, return (state, checked step, f0, alpha0 of the checked step)."""
    a, st = new_alloc(core, c.cfg, c.f0, c.alpha0)
    assert st == DP_OK, f"init failed ({st}) on {c.kind}"
    for tau, mask in c.pre:
        solve(core, a, tau, mask)
    f0, al0 = state_arrays(core, a)
    return a, solve(core, a, c.tau, c.mask), f0, al0


# ---- independent statement of the per-step limits (eq. 44) -----------------------------------------------------------


def in_sector(alpha: float, lo: float, hi: float, tol: float) -> tuple[bool, float, float]:
    """(strictly inside by more than tol, ccw distance lo->alpha, width) for the ccw arc [lo, hi]."""
    w = (hi - lo) % TWO_PI
    a = (alpha - lo) % TWO_PI
    return (tol < a < w - tol), a, w


def limit_violations(core: ModuleType, cfg: dict[str, Any], f0: np.ndarray, alpha0: np.ndarray, mask: int,
                     f: np.ndarray, alpha: np.ndarray) -> list[str]:
    """Every limit of eq. (44) for one step, in the variant's arithmetic (thrust limits compared exactly)."""
    dt = dtype_of(core)
    tol = angle_tol(core)
    out: list[str] = []
    h = dt(cfg["dt_s"])
    for i, t in enumerate(cfg["thr"]):
        fi, ai, f0i, a0i = f[i], alpha[i], dt(f0[i]), dt(alpha0[i])
        if not (np.isfinite(fi) and np.isfinite(ai)):
            out.append(f"thr {i}: non-finite command")
            continue
        if not (-math.pi - tol <= float(ai) < math.pi + tol):
            out.append(f"thr {i}: alpha {ai} outside [-pi, pi)")
        if not (mask >> i) & 1:
            if fi != 0 or ai != a0i:
                out.append(f"thr {i}: unavailable but f={fi}, alpha moved")
            continue
        fmin, fmax = dt(t["f_min_N"]), dt(t["f_max_N"])
        lo = max(fmin, dt(f0i - dt(dt(t["df_dn_N_s"]) * h)))
        hi = min(fmax, dt(f0i + dt(dt(t["df_up_N_s"]) * h)))
        # inside at the start by more than the angle quantum (closer to an edge, either reading is right)
        inside0 = [in_sector(float(a0i), s["lo_rad"], s["hi_rad"], tol) for s in t["sectors"]]
        if any(x[0] for x in inside0) and fmin < 0:
            # reversible inside a sector: |f| may only fall, the sign is kept (D-ALLOC-10)
            lo, hi = (max(lo, dt(0.0)), min(hi, f0i)) if f0i >= 0 else (max(lo, f0i), min(hi, dt(0.0)))
        elif any(x[0] for x in inside0):
            hi = min(hi, max(f0i, lo))
        if hi < lo:  # outside [f_min, f_max]: one rate step toward it (D-ALLOC-3; signed for f_min < 0)
            if f0i < fmin:
                lo = hi = min(fmin, dt(f0i + dt(dt(t["df_up_N_s"]) * h)))
            else:
                lo = hi = max(fmax, dt(f0i - dt(dt(t["df_dn_N_s"]) * h)))
        if not (lo <= fi <= hi):
            out.append(f"thr {i}: f={fi!r} outside [{lo!r}, {hi!r}] (f0={f0i!r})")
        da = float(wrap_pi(float(ai) - float(a0i)))
        step = float(dt(dt(t["dalpha_max_rad_s"]) * h))
        if t.get("kind", "AZIMUTH") == "TUNNEL":
            step = 0.0
            if abs(float(wrap_pi(float(ai) - t["alpha_fixed_rad"]))) > tol:
                out.append(f"thr {i}: tunnel azimuth {ai!r} is not its fixed {t['alpha_fixed_rad']!r}")
        if abs(da) > step + tol:
            out.append(f"thr {i}: |dalpha|={abs(da)!r} > {step!r}")
        for k, s in enumerate(t["sectors"]):
            ins, arc, w = in_sector(float(ai), s["lo_rad"], s["hi_rad"], tol)
            was, arc0, _ = inside0[k]
            if was:
                # inside at the start: only toward the nearer edge, never deeper
                d0 = min(arc0, w - arc0)
                if ins and min(arc, w - arc) > d0 + tol:
                    out.append(f"thr {i}: went deeper into sector {k}")
            elif ins:
                out.append(f"thr {i}: alpha={ai!r} entered sector {k} [{s['lo_rad']}, {s['hi_rad']}]")
    return out


# ---- the nonlinear problem, eqs. (42)-(44), by scipy SLSQP (the bound: test_alloc_slsqp.py) ------------------------


def b_scaled(cfg: dict, alpha: np.ndarray) -> np.ndarray:
    x = np.array([t["x_m"] for t in cfg["thr"]])
    y = np.array([t["y_m"] for t in cfg["thr"]])
    c, s = np.cos(alpha), np.sin(alpha)
    return np.vstack([c, s, (x * s - y * c) / cfg["l_ref_m"]])


def slsqp(cfg: dict, alpha0: np.ndarray, tau_s: np.ndarray, lb: np.ndarray, ub: np.ndarray,
          starts: list[np.ndarray]) -> tuple[float, np.ndarray] | None:
    from scipy.optimize import minimize

    n = cfg["n_thr"]
    Q, U, W = np.array(cfg["Q"]), np.array(cfg["U"]), np.array(cfg["W"])

    def cost(v: np.ndarray) -> float:
        return float(Q @ v[:n] ** 2 + U @ v[n:2 * n] ** 2 + W @ v[2 * n:] ** 2)

    def grad(v: np.ndarray) -> np.ndarray:
        return np.concatenate([2 * Q * v[:n], 2 * U * v[n:2 * n], 2 * W * v[2 * n:]])

    def eq(v: np.ndarray) -> np.ndarray:
        return v[2 * n:] + b_scaled(cfg, alpha0 + v[n:2 * n]) @ v[:n] - tau_s

    bounds = list(zip(lb, ub, strict=True)) + [(None, None)] * 3
    best: tuple[float, np.ndarray] | None = None
    for x0 in starts:
        v0 = np.concatenate([x0, tau_s - b_scaled(cfg, alpha0 + x0[n:]) @ x0[:n]])
        r = minimize(cost, v0, jac=grad, method="SLSQP", bounds=bounds,
                     constraints=[{"type": "eq", "fun": eq}], options={"ftol": 1e-14, "maxiter": 500})
        v = np.clip(r.x, [b[0] if b[0] is not None else -np.inf for b in bounds],
                    [b[1] if b[1] is not None else np.inf for b in bounds])
        v[2 * n:] = tau_s - b_scaled(cfg, alpha0 + v[n:2 * n]) @ v[:n]  # exact slack at the returned point
        c = cost(v)
        if best is None or c < best[0]:
            best = (c, v)
    return best


def linearisation_bound(cfg: dict, f0: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> float:
    n = cfg["n_thr"]
    E = np.zeros(3)
    for i, t in enumerate(cfg["thr"]):
        if not lb[n + i] < ub[n + i]:
            continue  # pinned azimuth: the QP column is exact
        d = max(abs(lb[n + i]), abs(ub[n + i]))
        fl = max(f0[i], cfg["f_turn_N"]) / cfg["f_ref_N"]
        df = max(ub[i] - fl, fl - lb[i], 0.0)
        c = np.array([1.0, 1.0, math.hypot(t["x_m"], t["y_m"]) / cfg["l_ref_m"]])
        E += c * (ub[i] * d * d / 2 + df * d)
    return float(math.sqrt(np.array(cfg["W"]) @ E ** 2))


def compare(core: ModuleType, cases: int, seed: int, ref_weights: bool, ref_ship: bool = False) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    ref = reference_cfg()
    ref["max_iter"] = ITER_MAX   # the optimum is compared: solved to convergence, not the shipped cap (D-ALLOC-7)
    gaps, bounds_, res_a, res_n = [], [], [], []
    for k in range(cases):
        if ref_ship:
            c = random_case(rng, kind=KINDS[k % len(KINDS)], cfg=ref)
        else:
            c = random_case(rng, kind=KINDS[k % len(KINDS)], n_thr=int(rng.integers(1, 9)))
        if ref_weights:
            n = c.cfg["n_thr"]
            c.cfg.update({"Q": [ref["Q"][0]] * n, "U": [ref["U"][0]] * n, "W": list(ref["W"])})
        a, s, f0, al0 = run_case(core, c)
        if s.status != DP_OK:
            continue
        qp = read_qp(a)
        n = c.cfg["n_thr"]
        al0d = al0.astype(np.float64)
        zf = s.f.astype(np.float64) / c.cfg["f_ref_N"]
        da = wrap_pi(s.alpha.astype(np.float64) - al0d)
        Q, U, W = np.array(c.cfg["Q"]), np.array(c.cfg["U"]), np.array(c.cfg["W"])
        r_a = qp.tau_s - b_scaled(c.cfg, al0d + da) @ zf
        j_a = float(Q @ zf ** 2 + U @ da ** 2 + W @ r_a ** 2)
        za = np.concatenate([zf, da])
        best = slsqp(c.cfg, al0d, qp.tau_s, qp.lb, qp.ub, [za, np.clip(np.zeros(2 * n), qp.lb, qp.ub)])
        assert best is not None
        j_n, v = best
        E = linearisation_bound(c.cfg, f0.astype(np.float64), qp.lb, qp.ub)
        bound = 2 * E * (math.sqrt(max(s.cost, 0.0)) + math.sqrt(j_n)) + 4 * E * E + 1e-7 * max(j_n, 1e-3)
        gap = j_a - j_n
        assert gap <= bound, f"case {k} ({c.kind}, n={n}): gap {gap:.3e} > bound {bound:.3e}"
        gaps.append(gap / max(j_n, 1e-9))
        bounds_.append(bound / max(j_n, 1e-9))
        res_a.append(float(np.sqrt(W @ r_a ** 2)))
        res_n.append(float(np.sqrt(W @ v[2 * n:] ** 2)))
    g = np.array(gaps)
    return {"cases": len(g), "rel_gap_median": float(np.median(g)), "rel_gap_p99": float(np.percentile(g, 99)),
            "rel_gap_max": float(g.max()), "rel_bound_median": float(np.median(bounds_)),
            "residual_W_alloc_median": float(np.median(res_a)), "residual_W_slsqp_median": float(np.median(res_n))}
