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

At-sea indices (``at_sea``, every run; D-SEA-5), over the station-keeping window t >= from_s (scenario
[metrics] from_s, default half the run). They are taken on the LOW-FREQUENCY position, what DP controls: the
true state of the eq. (1) hull, which never contains the first-order wave motion (that is superposed in what the
sensors see only, waves.py), so no filter is needed to separate it; the wave-frequency motion is reported beside:
    footprint_p95_m:     95th percentile of the horizontal error radius sqrt(e_x^2 + e_y^2), m
    heading_p95_deg:     95th percentile of |e_psi|, deg
    thrust_variation_N:  mean |f_cmd,i(k) - f_cmd,i(k-1)| per control step, per thruster, N (commands: the
                         hunting the controller asks of the drives)
    azimuth_travel_deg_h: sum |wrap(alpha_i(k) - alpha_i(k-1))| of the ACTUAL azimuths / window, deg per hour
    azimuths_lined_up:   fraction of the window in which the actual azimuths point one way: the mean resultant
                         length |mean_i exp(j alpha_i)| above LINED_UP (0.8: four azimuths spread evenly over
                         +-50 deg; an opposed X gives 0). Lined up, the allocation has no yaw moment to spare
                         (D-SEA-6)
    power_kW:            mean of P_i = k_P |f_i|^1.5 over the window, actual thrust, per thruster and total, with
                         k_P = P_rated / f_rated^1.5 = 450 kW / (65 kN)^1.5 = 0.02716 W N^-1.5 (fixed-pitch
                         propeller: momentum theory P ~ f^1.5 / sqrt(2 rho A); rating from about 0.145 kN of
                         bollard pull per kW, typical of ducted fixed-pitch thrusters)
    wave_band:           power of f_cmd,i in the band [f_p / sqrt 2, sqrt 2 f_p] around f_p = 1/Tp (Welch PSD,
                         Hann, 1024-sample segments, mean removed): band power N^2, its rms kN and the fraction of
                         the variance of f_cmd,i it holds; None without waves
    wf_motion:           std of the first-order motion (N m, E m, psi deg) and the 95th-percentile radius of the
                         total (LF + WF) position error, when the run has first-order waves
    feed_err_p95:        95th percentile of |eta_in - eta_LF| (radius m, heading deg): how far what the controller
                         was given is from the LF truth (0 with ideal sensors)
    estimate_err_p95:    the same for the core's LF estimate eta_hat, when the core reports one
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .angles import wrap_pi

#: power proxy P = k_P |f|^1.5 (W, f in N): 450 kW at 65 kN
POWER_RATED_W = 450.0e3
POWER_RATED_F_N = 65.0e3
POWER_K = POWER_RATED_W / POWER_RATED_F_N ** 1.5
#: wave band around f_p = 1/Tp: [f_p / WAVE_BAND, f_p * WAVE_BAND]
WAVE_BAND = math.sqrt(2.0)
WELCH_NPERSEG = 1024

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
    "at_sea": {
        "from_s": "s (start of the station-keeping window)",
        "footprint_p95_m": "m, 95th percentile of the LF error radius",
        "heading_p95_deg": "deg, 95th percentile of the LF |e_psi|",
        "thrust_variation_N": "N per control step per thruster (mean |delta f_cmd|)",
        "azimuth_travel_deg_h": "deg per hour per thruster (actual azimuth)",
        "power_kW": "kW per thruster (mean k_P |f|^1.5, actual thrust)",
        "power_total_kW": "kW",
        "wave_band": "band_hz [lo, hi]; power_N2, rms_kN, fraction per thruster (f_cmd)",
        "wf_motion": "std_N_m, std_E_m, std_psi_deg; total_footprint_p95_m",
        "feed_err_p95": "[m, deg]",
        "estimate_err_p95": "[m, deg]",
    },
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


def p95(x: np.ndarray) -> float:
    return float(np.percentile(np.asarray(x, dtype=float), 95.0)) if np.size(x) else float("nan")


def _radius_heading(e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(horizontal radius m, |heading| deg) of an (n, 3) error in m, m, rad; heading wrapped."""
    rad = np.hypot(e[:, 0], e[:, 1])
    hd = np.abs(np.degrees(wrap_pi(e[:, 2])))
    return rad, hd


def band_power(x: np.ndarray, fs_hz: float, band_hz: tuple[float, float],
               nperseg: int = WELCH_NPERSEG) -> tuple[float, float]:
    """(power in band, total variance) of x: Welch PSD (Hann, 50 % overlap, mean removed) integrated over the band
    (one-sided, units of x^2), and the variance of x."""
    from scipy.signal import welch
    x = np.asarray(x, dtype=float)
    if x.size < 16:
        return 0.0, 0.0
    f, P = welch(x, fs=fs_hz, window="hann", nperseg=min(nperseg, x.size), detrend="constant")
    df = f[1] - f[0]
    sel = (f >= band_hz[0]) & (f <= band_hz[1])
    return float(P[sel].sum() * df), float(np.var(x))


#: mean resultant length of the azimuths' unit vectors above which they count as lined up (at_sea)
LINED_UP = 0.8


def lined_up_fraction(alpha: np.ndarray) -> float:
    """Fraction of the samples (rows of alpha, rad, one column per thruster) whose azimuths are lined up."""
    r = np.abs(np.mean(np.exp(1j * np.asarray(alpha, dtype=float)), axis=1))
    return float(np.mean(r > LINED_UP))


def at_sea(t: np.ndarray, e_rad: np.ndarray, f_cmd: np.ndarray, f_act: np.ndarray, alpha_act: np.ndarray,
           from_s: float, Tp_s: float | None = None, eta_wf: np.ndarray | None = None,
           eta_in: np.ndarray | None = None, eta_lf: np.ndarray | None = None,
           eta_hat: np.ndarray | None = None) -> dict[str, Any]:
    """At-sea indices (module docstring) over t >= from_s. e_rad: LF error (n, 3); f_cmd, f_act, alpha_act (n, n_thr);
    eta_wf: first-order motion (n, 3) earth frame; eta_in / eta_hat: controller input / LF estimate against eta_lf."""
    sel = t >= from_s - 1e-9
    if np.count_nonzero(sel) < 2:
        raise ValueError(f"at_sea: the window t >= {from_s} s holds fewer than two samples")
    ts = t[sel]
    dt = float(np.median(np.diff(ts)))
    span_h = (ts[-1] - ts[0]) / 3600.0
    rad, hd = _radius_heading(e_rad[sel])
    fc = f_cmd[sel]
    dv = np.abs(np.diff(fc, axis=0)).mean(axis=0)
    da = np.abs(wrap_pi(np.diff(alpha_act[sel], axis=0))).sum(axis=0)
    pw = POWER_K * np.abs(f_act[sel]) ** 1.5 / 1.0e3
    out: dict[str, Any] = {
        "from_s": float(ts[0]),
        "footprint_p95_m": p95(rad),
        "heading_p95_deg": p95(hd),
        "thrust_variation_N": dv.tolist(),
        "azimuth_travel_deg_h": (np.degrees(da) / span_h).tolist() if span_h > 0 else [0.0] * fc.shape[1],
        "azimuths_lined_up": lined_up_fraction(alpha_act[sel]),
        "power_kW": pw.mean(axis=0).tolist(),
        "power_total_kW": float(pw.sum(axis=1).mean()),
        "wave_band": None,
        "wf_motion": None,
        "feed_err_p95": None,
        "estimate_err_p95": None,
    }
    if Tp_s is not None and Tp_s > 0.0:
        fp = 1.0 / Tp_s
        band = (fp / WAVE_BAND, fp * WAVE_BAND)
        bp = [band_power(fc[:, i], 1.0 / dt, band) for i in range(fc.shape[1])]
        out["wave_band"] = {"Tp_s": float(Tp_s), "band_hz": [band[0], band[1]],
                            "power_N2": [b[0] for b in bp], "rms_kN": [math.sqrt(b[0]) / 1e3 for b in bp],
                            "fraction": [b[0] / b[1] if b[1] > 0 else 0.0 for b in bp]}
    if eta_wf is not None:
        w = eta_wf[sel]
        tot = np.hypot(e_rad[sel, 0] + w[:, 0], e_rad[sel, 1] + w[:, 1])
        out["wf_motion"] = {"std_N_m": float(np.std(w[:, 0])), "std_E_m": float(np.std(w[:, 1])),
                            "std_psi_deg": float(np.degrees(np.std(w[:, 2]))), "total_footprint_p95_m": p95(tot)}
    if eta_lf is not None:
        for key, est in (("feed_err_p95", eta_in), ("estimate_err_p95", eta_hat)):
            if est is not None:
                r2, h2 = _radius_heading(est[sel] - eta_lf[sel])
                out[key] = [p95(r2), p95(h2)]
    return out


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
    m["at_sea"] = at_sea_of(res)
    return m


def at_sea_of(res: Any) -> dict[str, Any]:
    """at_sea() of a sim.Result: LF error of the true hull state, window from the scenario's [metrics] from_s."""
    from .waves import peak_period_s
    scn = res.scenario
    Tp = peak_period_s(scn.sea.T01_s) if scn.sea.Hs_m > 0.0 else None
    inp = res.info.get("inputs")
    eta_in = np.array(inp["eta"], dtype=float) if inp is not None else None
    eta_hat = np.asarray(res.out["eta_hat"], dtype=float) if "eta_hat" in res.out else None
    return at_sea(res.t, res.error(), res.out["f_cmd_N"], res.f_act, res.alpha_act, scn.metrics_from_s, Tp,
                  res.eta_wf, eta_in, res.eta, eta_hat)


def fmt(x: float | None, nd: int = 3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "never"
    return f"{x:.{nd}g}"
