"""Closed loop through the navigation estimator (firmware/core/dp_nav.h) without the SIL sensor module.

The paper's Case 2 ship and sea (``case2-ftc-ado-ads-kchi-half``: Hs 2.5 m, the shipped defaults) is run with the
SIL's own Vessel, Environment and Thrusters, but the controller reads what a ship's sensors would give: the
low-frequency pose of eq. (1) plus a first-order wave motion (a sum of sinusoids drawn from the sea state's ITTC
spectrum, scaled to 0.3 m / 0.3 deg standard deviation as in the issue's trial; a kinematic stand-in, not the SIL's
wave model) plus white sensor noise (GNSS 0.2 m at 5 Hz, gyro 0.05 deg at 10 Hz). Two runs, the same seed:

* MEASURED: those measurements fed raw to the paper's law, with a velocity sensor (true LF velocity plus the wave
  velocity plus 0.01 m/s, 0.01 deg/s noise), the paper's assumption;
* WAVE_FILTER: position and heading only, through the estimator (no velocity).

Checked on the last 150 s of 300 s: the LF estimate's error against the true LF pose, the true LF station-keeping
error, and the thrust command's wave-frequency content (the power of the total thrust command's spectrum between
0.5 w0 and 2 w0, w0 = 0.7 rad/s) against the raw-fed run. Both arithmetic variants for the estimator run.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from holdfast_sil.environment import Environment, ittc_spectrum
from holdfast_sil.link import InProcessLink
from holdfast_sil.scenario import load_scenario
from holdfast_sil.thrusters import Thrusters
from holdfast_sil.vessel import Vessel

SCENARIO = "case2-ftc-ado-ads-kchi-half"
DURATION_S = 300.0
TAIL_S = 150.0
W0 = 0.7
MEAS_POS, MEAS_HDG = 1 << 0, 1 << 1  # dp_nav.h DP_MEAS_* (macros are not in the cffi module)


def wave_motion(t: np.ndarray, Hs: float, T1: float, std: tuple[float, float, float],
                seed: int) -> tuple[np.ndarray, np.ndarray]:
    """First-order motion (earth frame, m, m, rad) and its rate: 40 sinusoids with amplitudes from the ITTC
    spectrum, random phases per DOF, each DOF scaled to the given standard deviation."""
    rng = np.random.default_rng(seed)
    w = np.linspace(0.3, 2.0, 40)
    a = np.sqrt(2.0 * ittc_spectrum(w, Hs, T1) * (w[1] - w[0]))
    pos = np.zeros((len(t), 3))
    vel = np.zeros((len(t), 3))
    for i in range(3):
        ph = rng.uniform(0.0, 2.0 * np.pi, len(w))
        arg = np.outer(t, w) + ph
        p = np.sin(arg) @ a
        v = (np.cos(arg) * w) @ a
        s = std[i] / p.std()
        pos[:, i], vel[:, i] = s * p, s * v
    return pos, vel


def run(mode: str, variant: str = "double", seed: int = 7, wave_scale: float = 1.0,
        noise_scale: float = 1.0, nav: dict[str, Any] | None = None, gnss_every: int = 2) -> dict[str, Any]:
    scn = load_scenario(SCENARIO, {"duration_s": DURATION_S})
    cfg = scn.ctrl_cfg
    cfg["nav"] = {**cfg.get("nav", {}), **(nav or {}), "mode": mode}
    n_thr = len(scn.specs)
    link = InProcessLink(cfg, n_thr, variant)
    lib, ci, co = link.lib, link.last_in, link.last_out
    dt, n_sub = scn.dt_s, scn.n_sub
    h = dt / n_sub
    n = int(round(DURATION_S / dt)) + 1
    t = np.arange(n) * dt
    env = Environment(scn.sea, DURATION_S + 2 * dt, h / 2.0, scn.seed)
    ship = Vessel(cfg["model"]["M"], cfg["model"]["D"], scn.eta0, scn.nu0)
    thr = Thrusters(specs=scn.specs, faults=scn.faults, f=list(scn.f0), alpha=list(scn.alpha0))
    wf, wf_rate = wave_motion(t, scn.sea.Hs_m, scn.sea.T01_s, (0.3, 0.3, math.radians(0.3)), seed)
    wf, wf_rate = wave_scale * wf, wave_scale * wf_rate
    rng = np.random.default_rng(seed + 1)
    noise = noise_scale * rng.normal(0.0, [0.2, 0.2, math.radians(0.05)], (n, 3))
    vnoise = noise_scale * rng.normal(0.0, [0.01, 0.01, math.radians(0.01)], (n, 3))
    wave = mode == "WAVE_FILTER"
    log = {k: np.zeros((n, 3)) for k in ("eta", "eta_hat", "nu", "nu_hat")}
    f_cmd = np.zeros((n, n_thr))
    flags = np.zeros(n, dtype=np.int64)
    status = np.zeros(n, dtype=np.int64)
    y = [0.0, 0.0, 0.0]

    def fill(k: int) -> None:
        eta, nu = ship.eta, ship.nu
        psi = eta[2]
        if k % gnss_every == 0:  # 5 Hz GNSS (held between fixes when fed raw)
            y[0] = eta[0] + wf[k, 0] + noise[k, 0]
            y[1] = eta[1] + wf[k, 1] + noise[k, 1]
        y[2] = psi + wf[k, 2] + noise[k, 2]
        for i in range(3):
            ci.eta[i] = y[i]
            ci.eta_d[i] = scn.eta_d[i]
        c, s = math.cos(psi), math.sin(psi)
        # velocity sensor (MEASURED only): body-frame LF velocity plus the wave velocity, plus noise
        ci.nu[0] = nu[0] + c * wf_rate[k, 0] + s * wf_rate[k, 1] + vnoise[k, 0]
        ci.nu[1] = nu[1] - s * wf_rate[k, 0] + c * wf_rate[k, 1] + vnoise[k, 1]
        ci.nu[2] = nu[2] + wf_rate[k, 2] + vnoise[k, 2]
        ci.meas_flags = (MEAS_HDG | (MEAS_POS if k % gnss_every == 0 else 0)) if wave else 0
        for i in range(n_thr):
            ci.f_fb_N[i] = thr.f[i]
            ci.alpha_fb_rad[i] = thr.alpha[i]
        ci.avail_mask = thr.avail_mask(ship.t)

    try:
        fill(0)
        assert lib.dp_ctrl_reset(link.state, ci) == 0
        for k in range(n):
            ship.t = k * dt
            fill(k)
            status[k] = lib.dp_ctrl_step(link.state, ci, co)
            log["eta"][k] = ship.eta
            log["nu"][k] = ship.nu
            log["eta_hat"][k] = list(co.eta_hat)
            log["nu_hat"][k] = list(co.nu_hat)
            flags[k] = co.nav_flags
            fc = [co.f_cmd_N[i] for i in range(n_thr)]
            ac = [co.alpha_cmd_rad[i] for i in range(n_thr)]
            f_cmd[k] = fc
            if k == n - 1:
                break
            tau_j = thr.tau()
            for j in range(n_sub):
                if j:
                    tau_j = thr.tau()
                ship.step(h, tau_j, env.load)
                thr.step(h, fc, ac)
    finally:
        link.close()
    return {"t": t, "f_cmd": f_cmd, "flags": flags, "status": status, "eta_d": np.asarray(scn.eta_d), **log}


def tail(r: dict[str, Any]) -> np.ndarray:
    return r["t"] >= DURATION_S - TAIL_S


def wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2 * np.pi) - np.pi


def band_power(x: np.ndarray, dt: float, lo: float, hi: float) -> float:
    """Power of x (mean removed, Hann window) between lo and hi rad/s."""
    x = (x - x.mean()) * np.hanning(len(x))
    spec = np.abs(np.fft.rfft(x)) ** 2
    w = 2 * np.pi * np.fft.rfftfreq(len(x), dt)
    return float(spec[(w >= lo) & (w <= hi)].sum())


def summary(r: dict[str, Any]) -> dict[str, float]:
    sel = tail(r)
    e = r["eta"][sel] - r["eta_d"]
    e_est = r["eta_hat"][sel] - r["eta"][sel]
    ftot = r["f_cmd"][sel].sum(axis=1)
    return {
        "pos95_m": float(np.percentile(np.hypot(e[:, 0], e[:, 1]), 95)),
        "hdg95_deg": float(np.degrees(np.percentile(np.abs(wrap(e[:, 2])), 95))),
        "est_pos95_m": float(np.percentile(np.hypot(e_est[:, 0], e_est[:, 1]), 95)),
        "est_hdg95_deg": float(np.degrees(np.percentile(np.abs(wrap(e_est[:, 2])), 95))),
        "wf_power": band_power(ftot, 0.1, 0.5 * W0, 2.0 * W0),
        "dthrust_N": float(np.abs(np.diff(r["f_cmd"][sel], axis=0)).sum(axis=1).mean()),
    }


@pytest.fixture(scope="module")
def raw() -> dict[str, float]:
    return summary(run("MEASURED"))


def test_raw_fed_law_leaves_station(raw: dict[str, float]) -> None:
    """The paper's law fed the raw measurements (with a velocity sensor): the ship leaves station (the issue)."""
    print(f"\nraw-fed: {raw}")
    assert raw["pos95_m"] > 5.0 and raw["hdg95_deg"] > 10.0


@pytest.mark.parametrize("variant", ["double", "float"])
def test_wave_filter_estimate_and_thrust_wave_content(raw: dict[str, float], variant: str) -> None:
    r = run("WAVE_FILTER", variant)
    s = summary(r)
    print(f"\nraw-fed:     {raw}\nwave filter ({variant}): {s}")
    assert np.all(r["status"] == 0)
    assert np.all(np.isfinite(r["eta_hat"])) and np.all(np.isfinite(r["f_cmd"]))
    # no staleness or outlier flags with a healthy 5 Hz GNSS and 10 Hz gyro
    assert np.all(r["flags"][tail(r)] == 0)
    # the LF estimate against the true LF pose (95 %), under 0.3 m / 0.3 deg of waves and 0.2 m / 0.05 deg of
    # noise; measured 0.26 m / 0.18 deg (docs/nav.md)
    assert s["est_pos95_m"] < 0.35 and s["est_hdg95_deg"] < 0.25
    # station kept (true LF pose) and the wave-frequency content of the thrust command against the raw-fed law,
    # over eight sensor-noise seeds: one seed's figures scatter too far to assert on (the ratio 0.18-0.68 over
    # seeds 7-14 with the allocator solved to convergence, mean 0.35 / 0.36 double / float; heading up to
    # 1.9 deg). Measured with the shipped cap of 3 iterations (D-ALLOC-7): position p95 at most 0.87 / 0.91 m,
    # heading p95 mean 0.78 / 0.66 deg, ratio mean 0.22 / 0.30, at most 0.28 / 0.44.
    runs = [s] + [summary(run("WAVE_FILTER", variant, seed=seed)) for seed in range(8, 15)]
    ratio = [x["wf_power"] / raw["wf_power"] for x in runs]
    print(f"over seeds 7-14: position p95 max {max(x['pos95_m'] for x in runs):.3f} m, heading p95 mean "
          f"{np.mean([x['hdg95_deg'] for x in runs]):.3f} deg, wave-band ratio mean {np.mean(ratio):.3f} max "
          f"{max(ratio):.3f}")
    assert max(x["pos95_m"] for x in runs) < 1.0
    assert np.mean([x["hdg95_deg"] for x in runs]) < 1.0
    assert np.mean(ratio) < 0.4 and max(ratio) < 0.7
