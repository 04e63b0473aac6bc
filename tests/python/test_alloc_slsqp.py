"""The allocator against scipy SLSQP on the paper's nonlinear per-step problem, eqs. (42)-(44).

Variables f (as z_f = f / f_ref), alpha (as dalpha = alpha - alpha0) and the slack s (as s / tau_ref):
    min  sum Q_i z_fi^2 + sum U_i dalpha_i^2 + sum W_j s_j^2                       (eq. 42, scaled units)
    s.t. s + B_s(alpha0 + dalpha) z_f = tau_c / tau_ref                             (eq. 43, exact B)
         the allocator's box for this step                                          (eq. 44)
The box is the allocator's own (it encodes eq. 44 plus the idle-steering and sector-exit pins, D-ALLOC-2/4), so
the comparison isolates the one approximation the allocator makes: the linearisation of B(alpha) f (D-ALLOC-1).

Bound asserted (derived in docs/allocation.md, "Verification"): with e(z) the linearisation error, |e_j| <= E_j =
sum over free-azimuth thrusters c_ij (ub_fi d_i^2 / 2 + df_i d_i), c_i = (1, 1, r_i / l_ref), d_i the azimuth
box half-width, df_i the largest |z_f - f_lin / f_ref| in the box, E = ||E_j||_W. For the QP optimum z_A and any
feasible z_N,
    J_nl(z_A) - J_nl(z_N) <= 2 E (sqrt(J_lin(z_A)) + sqrt(J_nl(z_N))) + 4 E^2,
so a gap above that bound can only mean the allocator is not the QP optimum or the QP is not eq. (42)-(44)
linearised. A gap below zero is SLSQP finding only a local minimum (reported, not failed).
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np
from scipy.optimize import minimize
from test_alloc_cases import (
    DP_OK,
    KINDS,
    random_case,
    read_qp,
    reference_cfg,
    run_case,
    wrap_pi,
)


def b_scaled(cfg: dict, alpha: np.ndarray) -> np.ndarray:
    x = np.array([t["x_m"] for t in cfg["thr"]])
    y = np.array([t["y_m"] for t in cfg["thr"]])
    c, s = np.cos(alpha), np.sin(alpha)
    return np.vstack([c, s, (x * s - y * c) / cfg["l_ref_m"]])


def slsqp(cfg: dict, alpha0: np.ndarray, tau_s: np.ndarray, lb: np.ndarray, ub: np.ndarray,
          starts: list[np.ndarray]) -> tuple[float, np.ndarray] | None:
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


def test_slsqp_gap_random_configs(core_d: ModuleType) -> None:
    """Random geometry, limits and weights (dt up to 0.5 s, slew up to 30 deg/s: up to 15 deg per step)."""
    r = compare(core_d, 100, seed=31, ref_weights=False)
    print(f"\nSLSQP vs allocator, random configurations: {r}")
    assert r["cases"] >= 95


def test_slsqp_gap_reference_ship(core_d: ModuleType) -> None:
    """The reference ship (1 deg and 1 kN per step): the linearisation is tight, the gap small."""
    r = compare(core_d, 100, seed=32, ref_weights=True, ref_ship=True)
    print(f"\nSLSQP vs allocator, reference ship: {r}")
    assert r["cases"] >= 95
    assert r["rel_gap_p99"] < 1e-3
