"""The seagoing scenarios through the core's navigation estimator (DP_NAV_MODE_WAVE_FILTER; D-SEA-3).

These tests need the core's estimator (dp_ctrl_cfg_t.nav, dp_ctrl_in_t.meas_flags, dp_ctrl_out_t.eta_hat/nu_hat/
eta_wf/nav_flags) and the nav.mode key of the configuration schema. On a build without it they are collected and
FAIL at the first assertion, naming what is missing (never skipped).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from holdfast_sil import config, metrics, report, sim
from holdfast_sil.link import InProcessLink
from holdfast_sil.scenario import load_scenario

POS, HDG, VEL = sim.DP_MEAS_POS, sim.DP_MEAS_HDG, sim.DP_MEAS_VEL


def need_estimator() -> None:
    why = sim.wave_filter_unavailable()
    assert why is None, why


def test_estimator_scenarios_configure_the_core_in_wave_filter_mode():
    need_estimator()
    scn = load_scenario("seagoing-hs25-est")
    assert scn.nav == "wave_filter"
    link = InProcessLink(scn.ctrl_cfg, len(scn.specs))
    try:
        assert int(link.cfg.nav.mode) == 1  # DP_NAV_MODE_WAVE_FILTER
    finally:
        link.close()
    raw = load_scenario("seagoing-hs25-raw")
    link = InProcessLink(raw.ctrl_cfg, len(raw.specs))
    try:
        assert int(link.cfg.nav.mode) == 0  # DP_NAV_MODE_MEASURED, the default
    finally:
        link.close()
    assert "nav.mode" in dict(config.flatten(scn.ctrl_cfg))
    # the wave model is matched to the scenario's sea, as an operator enters it: omega0 = 4.85 / T1 (docs/nav.md)
    for name, T1 in (("seagoing-hs25-est", 7.0), ("seagoing-hs40-est", 8.0)):
        s = load_scenario(name)
        assert s.sea.T01_s == T1
        assert np.allclose(s.ctrl_cfg["nav"]["omega0_rad_s"], 4.849 / T1, rtol=1e-3)
        assert np.allclose(s.ctrl_cfg["nav"]["omega_c_rad_s"], 1.1 * 4.849 / T1, rtol=1e-3)
    # an explicit value wins
    s = load_scenario("seagoing-hs25-est", {"config.nav.omega0_rad_s": [0.5, 0.5, 0.5]})
    assert s.ctrl_cfg["nav"]["omega0_rad_s"] == [0.5, 0.5, 0.5]


def test_meas_flags_mark_fresh_samples_and_the_estimate_beats_the_raw_feed():
    need_estimator()
    r = sim.run(load_scenario("seagoing-hs25-est", {"duration_s": 150.0, "metrics.from_s": 75.0}))
    inp = r.info["inputs"]
    flags = np.asarray(inp["meas_flags"], dtype=np.uint32)
    k = np.arange(len(r.t))
    # GNSS 1 Hz with 0.2 s latency: fresh two periods after each whole second (and the primed fixes at engage)
    want_pos = (k % 10 == 2) | (k == 0)
    assert np.array_equal((flags & POS) != 0, want_pos)
    assert np.all((flags & HDG) != 0)          # gyro 10 Hz
    assert np.all((flags & VEL) == 0)          # no velocity sensor
    # the age of each fresh sample at the step it is flagged: the GNSS latency, 0 for the gyro (and 0 when unflagged)
    # (at engage, k = 0, the latest fix is the one taken at -1 s and delivered at -0.8 s: age 1.0 s)
    pos_lag = np.asarray(inp["pos_lag_s"], dtype=float)
    assert abs(pos_lag[0] - 1.0) < 1e-9
    assert np.allclose(pos_lag[want_pos & (k > 0)], 0.2, atol=1e-9) and np.all(pos_lag[~want_pos] == 0.0)
    assert np.all(np.asarray(inp["hdg_lag_s"], dtype=float) == 0.0)
    for key in ("eta_hat", "nu_hat", "eta_wf", "nav_flags"):
        assert key in r.out, key
        assert np.all(np.isfinite(r.out[key]))
    m = metrics.from_result(r)["at_sea"]
    assert m["estimate_err_p95"] is not None
    assert m["estimate_err_p95"][0] < m["feed_err_p95"][0]
    assert m["estimate_err_p95"][1] < m["feed_err_p95"][1]
    assert np.all(np.isfinite(r.eta)) and set(np.unique(r.status)) <= {0, -5}


POS_STALE = 1 << 0  # dp_nav.h DP_NAV_FLAG_POS_STALE


def test_dropout_raises_the_stale_flag_at_its_age_and_recovers_without_a_jump():
    """A 10 s GNSS dropout: no position flagged in the gap; DP_NAV_FLAG_POS_STALE from the configured age
    (stale_pos_s after the last fix's sample time) to the re-acquisition after it; the LF estimate's error
    bounded (< 2 m) over the gap and after it; no step of eta_hat on recovery larger than 1.5 times the
    steady-state steps. (The issue's goal, LF radius < 1 m, is a benchmark in the report and is not met: the
    station-keeping error before the dropout already exceeds it, docs/sil.md "At sea".)"""
    need_estimator()
    r = sim.run(load_scenario("seagoing-hs25-dropout-est", {"duration_s": 160.0,
                                                            "sensors.gnss.dropouts": [[100.0, 110.0]]}))
    flags = np.asarray(r.info["inputs"]["meas_flags"], dtype=np.uint32)
    gap = (r.t > 100.25) & (r.t < 110.15)
    assert np.all((flags[gap] & POS) == 0)
    assert np.any((flags[r.t > 110.15] & POS) != 0)
    stale_s = r.scenario.ctrl_cfg["nav"]["stale_pos_s"]
    nav_flags = r.out["nav_flags"].astype(np.uint32)
    stale = (nav_flags & POS_STALE) != 0
    last_fix_t = r.t[(flags & POS) != 0][r.t[(flags & POS) != 0] < 100.25].max() - 0.2  # sample time
    first_stale_t = r.t[stale & (r.t > 90.0)].min()
    assert abs(first_stale_t - (last_fix_t + stale_s)) <= 0.15, (first_stale_t, last_fix_t)
    assert not stale[(r.t < 100.0) & (r.t > 5.0)].any()
    # recovery: reacq_n (3) consecutive in-gate fixes at 1 Hz (110.2, 111.2, 112.2 s), then fresh again
    assert stale[(r.t > 101.2) & (r.t < 112.1)].all()
    assert not stale[r.t > 112.3].any()
    # dead reckoning over the gap: the LF estimate drifts (measured 1.5 m at 10 s against 0.8 m before it, the
    # slowly varying wave drift the bias model cannot follow, docs/nav.md "At sea, end to end"): bounded, not followed
    hat_err = np.hypot(*(r.out["eta_hat"][:, :2] - r.eta[:, :2]).T)
    assert hat_err[(r.t >= 100.0) & (r.t <= 140.0)].max() < 2.0
    # no jump on recovery: eta_hat moves at each accepted 1 Hz fix by w_c h y~ (h = corr_dt_max_s = 0.5 s), in
    # steady state up to about 0.4 m (docs/nav.md "At sea, end to end"); after the gap the steps stay of that size
    # (measured 0.51 against 0.42 m), the re-acquired fixes do not pull it over at once
    step_hat = np.hypot(*np.diff(r.out["eta_hat"][:, :2], axis=0).T)
    t1 = r.t[1:]
    steady = step_hat[(t1 >= 70.0) & (t1 < 100.0)].max()
    assert step_hat[(t1 >= 110.0) & (t1 < 125.0)].max() <= 1.5 * steady


def test_a_50_m_jump_is_not_followed():
    """A 50 m jump for 10 s is refused: the ship does what it does when the same 10 s of fixes are missing (the
    counterfactual: the same seed and sea with a 10 s dropout instead; dead reckoning over the gap moves it
    against the run with every fix by up to 0.7 m), never what following 50 m would do. Measured: the two runs'
    trajectories are identical. At 60 s the ship is still closing in, 2.4 m off."""
    need_estimator()
    over = {"duration_s": 120.0}
    r = sim.run(load_scenario("seagoing-hs25-jump-est", {
        **over, "sensors.gnss.jumps": [{"t_s": 60.0, "duration_s": 10.0, "offset_m": [50.0, 0.0]}]}))
    r0 = sim.run(load_scenario("seagoing-hs25-jump-est", {
        **over, "sensors.gnss.jumps": [], "sensors.gnss.dropouts": [[60.0, 70.0]]}))
    after = r.t >= 60.0
    rad = np.hypot(*r.error()[:, :2].T)
    rad0 = np.hypot(*r0.error()[:, :2].T)
    assert np.abs(rad - rad0)[after].max() < 0.05
    hat_err = np.hypot(*(r.out["eta_hat"][:, :2] - r.eta[:, :2]).T)
    assert hat_err[after].max() < 5.0


def test_after_a_long_dropout_the_estimator_catches_up_with_the_returned_fixes():
    """Hs 4 m, a 20 s GNSS dropout (seed 56): the estimate drifts 7.7 m from the ship in the gap. The returning
    fixes are inside the gate grown with the gap (9 m) but not its age-0 size (5 m); before the catch-up gate
    (D-NAV-13) the fix after the re-acquisition was rejected, the track went stale again and never came back (the
    ship lost: 152 m at 380 s). Now every fix is taken back and the ship returns to station."""
    r = sim.run(load_scenario("seagoing-hs40-est", {"seed": 56, "sensors.gnss.dropouts": [[200.0, 220.0]]}))
    t = r.t
    flags = np.asarray(r.out["nav_flags"]).astype(int)
    assert np.all(flags[(t > 203.0) & (t < 220.0)] & 1)                  # stale in the gap
    assert not np.any(flags[t > 225.0] & (1 | 4))                         # taken back: never stale nor an outlier
    err = np.hypot(*(np.asarray(r.out["eta_hat"])[:, :2] - r.eta[:, :2]).T)
    assert err[(t > 219.0) & (t < 220.0)].max() > 6.0                     # how far it had drifted (7.7 m)
    assert err[t > 260.0].max() < 3.0
    e = r.error()
    assert np.hypot(e[:, 0], e[:, 1])[t > 300.0].max() < 8.0              # back on station (Hs 4 m scatter)


def test_ideal_sensors_in_wave_filter_mode_flag_every_sample():
    need_estimator()
    r = sim.run(load_scenario("seagoing-hs25-est", {"duration_s": 20.0, "sensors.ideal": True}))
    flags = np.asarray(r.info["inputs"]["meas_flags"], dtype=np.uint32)
    assert np.all(flags == (POS | HDG | VEL))


def test_report_fills_the_estimator_column(tmp_path: Path):
    need_estimator()
    runs, mets, figs, pending = report.run_seagoing(tmp_path, n_jobs=1, bases=["seagoing-hs25"],
                                                    overrides={"duration_s": 40.0}, figures=False)
    assert pending is None and set(mets["seagoing-hs25"]) == set(report.SEA_COLUMNS)
    md = "\n".join(report.seagoing_md(runs, mets, figs, pending))
    assert "pending" not in md and "Goals through the estimator" in md
    assert "Goals with the DP PID and Kalman-designed yaw gains" in md  # the fourth column (report.SEA_LABELS)
    assert "Goals with a Doppler log in the estimator" in md  # the fifth (velocity aiding, D-NAV-14)
