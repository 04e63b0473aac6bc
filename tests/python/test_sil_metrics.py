"""Metrics against closed-form integrals of synthetic signals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from holdfast_sil import metrics


def test_iae_itse_and_control_index_of_exponential_decay():
    t = np.arange(0, 600.0001, 0.01)
    T = 20.0
    e0 = np.array([10.0, 5.0, math.radians(10.0)])
    e = e0 * np.exp(-t / T)[:, None]
    tau = np.tile([10e3, -20e3, 5e3], (t.size, 1))
    m = metrics.compute(t, e, tau, tau)
    H = 500.0
    e0d = np.array([10.0, 5.0, 10.0])  # e_psi in degrees
    iae = e0d * T * (1 - math.exp(-H / T))
    # int_0^H t e0^2 exp(-2t/T) dt = e0^2 (T/2)^2 [1 - exp(-2H/T)(1 + 2H/T)]
    itse = e0d ** 2 * (T / 2) ** 2 * (1 - math.exp(-2 * H / T) * (1 + 2 * H / T))
    np.testing.assert_allclose(m["iae"], iae, rtol=1e-5)
    np.testing.assert_allclose(m["itse"], itse, rtol=1e-5)
    np.testing.assert_allclose(m["control_index"], [100 * H, 400 * H, 25 * H], rtol=1e-9)
    np.testing.assert_allclose(m["control_index_alt"], np.array([10, 20, 5]) * H ** 3 / 3, rtol=1e-6)
    assert m["horizon_s"] == 500.0
    assert m["alloc_residual_max"] == [0.0, 0.0, 0.0]
    assert m["units"]["iae"].startswith("[m s")


def test_settle_time_and_steady_error():
    t = np.arange(0, 500.0001, 0.1)
    e = np.zeros((t.size, 3))
    e[:, 0] = np.where(t < 40.0, 1.0, 0.05)
    e[:, 2] = np.radians(np.where(t < 75.0, 0.5, 0.01))
    m = metrics.compute(t, e, np.zeros_like(e), np.zeros_like(e))
    assert m["settle_time_s"] == pytest.approx(75.0)
    assert m["settle_time_axis_s"][0] == pytest.approx(40.0)
    assert m["settle_time_axis_s"][1] == 0.0
    np.testing.assert_allclose(m["steady_max_abs_err"], [0.05, 0.0, 0.01], atol=1e-12)
    e[-1, 1] = 0.2  # out of the band at the very end: never settled
    m = metrics.compute(t, e, np.zeros_like(e), np.zeros_like(e))
    assert m["settle_time_s"] is None


def test_residual_and_chattering():
    t = np.arange(0, 10.0001, 0.1)
    tc = np.zeros((t.size, 3))
    tc[::2, 0] = 100.0  # alternates 100, 0: |delta| = 100 every step
    tT = tc * 0.5
    m = metrics.compute(t, np.zeros((t.size, 3)), tc, tT)
    assert m["chattering"][0] == pytest.approx(100.0)
    assert m["alloc_residual_max"][0] == pytest.approx(50.0)
    assert m["alloc_residual_mean"][0] == pytest.approx(50.0 * (t.size + 1) // 2 / t.size)


# ---- at-sea indices (D-SEA-5) ------------------------------------------------------------------------------------
def _sea_signals(n: int = 3001, dt: float = 0.1, n_thr: int = 4):
    t = np.arange(n) * dt
    z = np.zeros((n, n_thr))
    return t, z


def test_footprint_and_heading_percentiles():
    t, z = _sea_signals()
    e = np.zeros((t.size, 3))
    ang = 0.7 * t
    e[:, 0], e[:, 1] = 2.0 * np.cos(ang), 2.0 * np.sin(ang)  # on a 2 m circle
    e[:, 2] = np.radians(np.where(np.arange(t.size) % 100 < 96, 0.1, 3.0))  # 4 % of samples at 3 deg
    e[t < 100.0, :2] *= 50.0                                   # before the window: ignored
    m = metrics.at_sea(t, e, z, z, z, from_s=100.0)
    assert m["from_s"] == pytest.approx(100.0)
    assert m["footprint_p95_m"] == pytest.approx(2.0, rel=1e-9)
    assert m["heading_p95_deg"] == pytest.approx(0.1, rel=1e-6)
    e[:, 2] = np.radians(np.where(np.arange(t.size) % 100 < 90, 0.1, 3.0))  # 10 %: the 95th percentile is 3 deg
    assert metrics.at_sea(t, e, z, z, z, from_s=100.0)["heading_p95_deg"] == pytest.approx(3.0, rel=1e-6)
    assert metrics.at_sea(t, e, z, z, z, 0.0)["wave_band"] is None


def test_thrust_variation_azimuth_travel_and_power():
    t, z = _sea_signals()
    f = np.zeros_like(z)
    f[::2, 0] = 1000.0                              # |delta f| = 1000 N every step
    f[:, 1] = 65.0e3                                # constant full thrust
    a = np.zeros_like(z)
    a[:, 2] = (np.radians(5.0) * t + np.pi) % (2 * np.pi) - np.pi  # 5 deg/s, wrapping through +-180 deg
    a[:, 3] = np.radians(10.0) * np.sin(0.2 * t)
    m = metrics.at_sea(t, np.zeros((t.size, 3)), f, f, a, from_s=0.0)
    assert m["thrust_variation_N"][0] == pytest.approx(1000.0)
    assert m["thrust_variation_N"][1] == 0.0
    assert m["azimuth_travel_deg_h"][2] == pytest.approx(5.0 * 3600.0, rel=1e-9)
    # a sine of amplitude A and angular frequency w travels 4 A per period 2 pi / w
    want = 4 * 10.0 * (t[-1] / (2 * np.pi / 0.2)) / (t[-1] / 3600.0)
    assert m["azimuth_travel_deg_h"][3] == pytest.approx(want, rel=0.01)
    # P = k |f|^1.5 with 450 kW at 65 kN
    assert m["power_kW"][1] == pytest.approx(450.0, rel=1e-12)
    assert m["power_kW"][0] == pytest.approx(0.5 * metrics.POWER_K * 1000.0 ** 1.5 / 1e3, rel=1e-3)
    assert m["power_total_kW"] == pytest.approx(sum(m["power_kW"]), rel=1e-9)


def test_wave_band_power_of_a_sine_at_and_away_from_the_peak():
    t, z = _sea_signals(n=6001)
    Tp = 9.0
    f = np.zeros_like(z)
    f[:, 0] = 20e3 + 3e3 * np.sin(2 * np.pi * t / Tp)           # in the band: all its variance
    f[:, 1] = 20e3 + 3e3 * np.sin(2 * np.pi * t / 60.0)         # slow: outside
    f[:, 2] = 20e3 + 3e3 * np.sin(2 * np.pi * t / 2.0)          # fast: outside
    m = metrics.at_sea(t, np.zeros((t.size, 3)), f, f, z, from_s=0.0, Tp_s=Tp)
    wb = m["wave_band"]
    assert wb["band_hz"] == pytest.approx([1 / Tp / np.sqrt(2), np.sqrt(2) / Tp])
    assert wb["power_N2"][0] == pytest.approx(3e3 ** 2 / 2, rel=0.05)
    assert wb["rms_kN"][0] == pytest.approx(3.0 / np.sqrt(2), rel=0.03)
    assert wb["fraction"][0] > 0.95
    assert wb["fraction"][1] < 0.02 and wb["fraction"][2] < 0.02
    assert wb["power_N2"][3] == 0.0


def test_wave_motion_and_feed_error_are_reported_beside():
    t, z = _sea_signals()
    e = np.zeros((t.size, 3))
    wf = np.zeros((t.size, 3))
    wf[:, 0] = 0.3 * np.sqrt(2) * np.sin(0.7 * t)
    wf[:, 2] = np.radians(0.2) * np.sqrt(2) * np.sin(0.7 * t)
    lf = np.tile([10.0, 10.0, 0.1], (t.size, 1))
    fed = lf + wf
    m = metrics.at_sea(t, e, z, z, z, 0.0, 9.0, eta_wf=wf, eta_in=fed, eta_lf=lf, eta_hat=lf)
    w = m["wf_motion"]
    assert w["std_N_m"] == pytest.approx(0.3, rel=0.01) and w["std_E_m"] == 0.0
    assert w["std_psi_deg"] == pytest.approx(0.2, rel=0.01)
    assert w["total_footprint_p95_m"] == pytest.approx(0.3 * np.sqrt(2) * np.sin(0.95 * np.pi / 2), rel=0.02)
    assert m["feed_err_p95"][0] == pytest.approx(w["total_footprint_p95_m"], rel=1e-9)
    assert m["estimate_err_p95"] == [0.0, 0.0]
    with pytest.raises(ValueError):
        metrics.at_sea(t, e, z, z, z, from_s=1e4)


def test_report_at_sea_section_side_by_side(tmp_path):
    """The at-sea report section: ideal and raw-fed columns always, the estimator column when the core has the
    estimator ('pending' with the reason otherwise); metrics and figures written per run."""
    from holdfast_sil import report, sim
    runs, mets, figs, pending = report.run_seagoing(tmp_path, n_jobs=1, bases=["seagoing-hs25-jump"],
                                                    overrides={"duration_s": 30.0,
                                                               "sensors.gnss.jumps": [{"t_s": 12.0,
                                                                                       "duration_s": 5.0}]})
    assert pending == sim.wave_filter_unavailable()
    cols = mets["seagoing-hs25-jump"]
    assert {"ideal", "raw"} <= set(cols) and (("estimator" in cols) == (pending is None))
    assert cols["ideal"]["at_sea"]["feed_err_p95"] == [0.0, 0.0]
    assert cols["raw"]["at_sea"]["feed_err_p95"][0] > 0.1
    assert cols["raw"]["event"]["window_s"] == [12.0, 47.0]
    assert (tmp_path / "runs" / "seagoing-hs25-jump-raw" / "metrics.json").exists()
    assert {f.name for f in figs} >= {"sea-seagoing-hs25-jump-error.png", "sea-seagoing-hs25-jump-thrust-psd.png",
                                      "sea-seagoing-hs25-jump-feed.png"}
    md = "\n".join(report.seagoing_md(runs, mets, figs, pending))
    assert "| 95 % position footprint radius (m) |" in md and "Raw-fed against ideal" in md
    assert ("pending" in md) == (pending is not None)
    ts = np.load(tmp_path / "runs" / "seagoing-hs25-jump-raw" / "timeseries.npz")
    assert {"eta_wf", "nu_wf", "in_eta", "in_nu"} <= set(ts.files)


def test_lined_up_fraction_counts_azimuths_that_point_one_way():
    """metrics.lined_up_fraction (at_sea azimuths_lined_up, D-SEA-6): an opposed X is never lined up, four equal
    azimuths always, four spread evenly over +-40 deg are (resultant 0.87 > 0.8), over +-60 deg not (0.72)."""
    x = np.radians([-30.0, 30.0, -150.0, 150.0])
    same = np.full(4, 1.3)
    spread40 = np.radians([-40.0, -40.0 / 3, 40.0 / 3, 40.0])
    spread60 = np.radians([-60.0, -20.0, 20.0, 60.0])
    rows = np.array([x, same, spread40, spread60])
    assert metrics.lined_up_fraction(rows[[0]]) == 0.0
    assert metrics.lined_up_fraction(rows[[1]]) == 1.0
    assert metrics.lined_up_fraction(rows[[2]]) == 1.0
    assert metrics.lined_up_fraction(rows[[3]]) == 0.0
    assert metrics.lined_up_fraction(rows) == 0.5


def test_the_at_sea_section_adds_the_kalman_pid_column_where_a_base_has_one():
    """report.seagoing_jobs: the fourth column (the DP PID with Kalman-designed yaw gains, the configuration that
    meets the heading goal) runs for seagoing-hs25, which has a -est-pid-kalman file, and not for seagoing-hs40,
    which has none; never without the estimator."""
    from holdfast_sil import report
    cols = {(b, c) for b, c, _, _ in report.seagoing_jobs(["seagoing-hs25", "seagoing-hs40"], True)}
    assert ("seagoing-hs25", "pid-kalman") in cols and ("seagoing-hs40", "pid-kalman") not in cols
    assert {c for _, c, _, _ in report.seagoing_jobs(["seagoing-hs25"], False)} == {"ideal", "raw"}
    jobs = {c: n for _, c, n, _ in report.seagoing_jobs(["seagoing-hs25"], True)}
    assert jobs["pid-kalman"] == "seagoing-hs25-est-pid-kalman"
