"""Performance indices: the paper's Table 3 and holdfast's own (settle time, steady-state error, residual, chatter).

All integrals use the trapezoidal rule on the control-rate samples over [0, T] with T = 500 s (Table 3) or the
run's end if shorter. Errors are e = eta - eta_d (eq. 25) of the true state with e_psi wrapped and in DEGREES.

Table 3 (paper section 4.2):
    IAE_i  = int_0^T |e_i(t)| dt                 [m s, m s, deg s]
    ITSE_i = int_0^T t e_i(t)^2 dt               [m^2 s^2, m^2 s^2, deg^2 s^2]
    control index: printed as "int_0^500 tau^2 c(tau) d tau", which does not parse. holdfast's reading
    (D-SIL-6): the integral of the squared command,  CI_i = int_0^T tau_c,i(t)^2 dt  in kN^2 s (kN^2 m^2 s
    for yaw): it is the only reading whose order of magnitude matches the printed 10^4 - 10^5 values for a ship
    holding against tens of kN. The literal reading int_0^T t^2 |tau_c,i(t)| dt is reported beside it
    (``control_index_alt``, kN s^3).
Further indices:
    settle_time_s: the earliest t_s such that |e_x|, |e_y| < 0.1 m and |e_psi| < 0.1 deg for every sample
        t >= t_s to the end of the run; None if the last sample violates it;
    steady_max_abs_err: max |e_i| over the last 100 s;
    alloc_residual: |tau_c - tau_T| per axis (tau_T = B(alpha) f of the ACTUAL thruster states), mean and max;
    chattering: mean |tau_c(k) - tau_c(k-1)| per control step, per axis (N, N, N m).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

SETTLE_POS_M = 0.1
SETTLE_PSI_DEG = 0.1
TABLE3_T_S = 500.0
STEADY_WINDOW_S = 100.0

UNITS = {
    "settle_time_s": "s",
    "settle_time_axis_s": "s per axis [x, y, psi]",
    "iae": "[m s, m s, deg s]",
    "itse": "[m^2 s^2, m^2 s^2, deg^2 s^2]",
    "control_index": "[kN^2 s, kN^2 s, kN^2 m^2 s] (int tau_c^2 dt)",
    "control_index_alt": "[kN s^3, kN s^3, kN m s^3] (int t^2 |tau_c| dt)",
    "steady_max_abs_err": "[m, m, deg] over the last 100 s",
    "alloc_residual_mean": "[N, N, N m]",
    "alloc_residual_max": "[N, N, N m]",
    "chattering": "[N, N, N m] mean |delta tau_c| per control step",
    "horizon_s": "s",
}


def trapz(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Trapezoidal integral along axis 0."""
    dt = np.diff(t)
    return (0.5 * (y[1:] + y[:-1]) * dt.reshape((-1,) + (1,) * (y.ndim - 1))).sum(axis=0)


def errors_deg(e_rad: np.ndarray) -> np.ndarray:
    """Copy of an (n, 3) array with its third (heading) column converted from rad to deg."""
    e = np.array(e_rad, dtype=float)
    e[:, 2] = np.degrees(e[:, 2])
    return e


SETTLE_TOL = (SETTLE_POS_M, SETTLE_POS_M, SETTLE_PSI_DEG)


def settle_time(t: np.ndarray, e: np.ndarray, tol: Sequence[float] = SETTLE_TOL) -> float | None:
    """Earliest sample time after which every |e_i| < tol_i to the end (e (n, k) in m, m, deg, k = len(tol));
    None if the last sample is outside."""
    inside = np.all(np.abs(e) < np.asarray(tol), axis=1)
    if not inside[-1]:
        return None
    out = np.nonzero(~inside)[0]
    if out.size == 0:
        return float(t[0])
    return float(t[out[-1] + 1])


def settle_time_axis(t: np.ndarray, e: np.ndarray) -> list[float | None]:
    """settle_time of each axis on its own (x, y, psi)."""
    return [settle_time(t, e[:, [i]], (SETTLE_TOL[i],)) for i in range(3)]


def compute(t: np.ndarray, e_rad: np.ndarray, tau_c: np.ndarray, tau_T: np.ndarray,
            horizon_s: float = TABLE3_T_S) -> dict[str, Any]:
    """All indices of one run. t (n,), e_rad (n, 3) in m, m, rad; tau_c, tau_T (n, 3) in N, N, N m."""
    e = errors_deg(e_rad)
    sel = t <= horizon_s + 1e-9
    ts, es, tcs = t[sel], e[sel], tau_c[sel]
    iae = trapz(np.abs(es), ts)
    itse = trapz(ts[:, None] * es ** 2, ts)
    tc_k = tcs / 1.0e3
    ci = trapz(tc_k ** 2, ts)
    ci_alt = trapz(ts[:, None] ** 2 * np.abs(tc_k), ts)
    win = t >= t[-1] - STEADY_WINDOW_S - 1e-9
    steady = np.abs(e[win]).max(axis=0)
    resid = np.abs(tau_c - tau_T)
    chat = np.abs(np.diff(tau_c, axis=0)).mean(axis=0) if len(t) > 1 else np.zeros(3)
    return {
        "settle_time_s": settle_time(t, e),
        "settle_time_axis_s": settle_time_axis(t, e),
        "iae": iae.tolist(),
        "itse": itse.tolist(),
        "control_index": ci.tolist(),
        "control_index_alt": ci_alt.tolist(),
        "steady_max_abs_err": steady.tolist(),
        "alloc_residual_mean": resid.mean(axis=0).tolist(),
        "alloc_residual_max": resid.max(axis=0).tolist(),
        "chattering": chat.tolist(),
        "horizon_s": float(min(horizon_s, t[-1])),
        "units": UNITS,
    }


def from_result(res: Any) -> dict[str, Any]:
    """Indices of a sim.Result; tau_T is the force the (simulated) thrusters actually put on the hull."""
    m = compute(res.t, res.error(), res.out["tau_c"], res.tau_hull)
    m["scenario"] = res.scenario.name
    m["seed"] = res.scenario.seed
    m["duration_s"] = res.scenario.duration_s
    m["wall_s"] = res.wall_s
    m["status_counts"] = {str(int(k)): int(v) for k, v in zip(*np.unique(res.status, return_counts=True),
                                                                strict=True)}
    m["counters"] = dict(res.counters)
    m["finite"] = bool(np.all(np.isfinite(res.eta)) and np.all(np.isfinite(res.out["tau_c"])))
    return m


def fmt(x: float | None, nd: int = 3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "never"
    return f"{x:.{nd}g}"
