"""Sensors (sensors.py, D-SEA-2) and the raw-fed controller input (D-SEA-3): rates, latency, noise statistics,
bias drift, dropouts, jumps, wrap, seeding, validation; and the closed loop in MEASURED mode with realistic sensors.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from holdfast_sil import sim
from holdfast_sil.scenario import ScenarioError, load_scenario
from holdfast_sil.sensors import (
    RawFeed,
    SensorError,
    Sensors,
    gauss_markov,
    sensors_from,
    wrap_pi,
)

DT = 0.1


def quiet(**gnss):
    """Noise-free sensors (so that every value can be checked exactly), with GNSS overrides."""
    return sensors_from({"ideal": False, "gnss": {"noise_m": 0.0, "bias_sigma_m": 0.0, **gnss},
                         "gyro": {"noise_deg": 0.0}})


def truth(t):
    """A ship moving north-east at constant speed and turning slowly (earth-frame pose, body velocity)."""
    psi = 0.2 + 0.01 * t
    return [1.0 + 0.5 * t, 2.0 - 0.25 * t, psi], [0.0, 0.0, 0.01]


def drive(s: Sensors, n: int):
    s.prime(truth)
    return [s.step(k, *truth(k * DT)) for k in range(n)]


def test_rate_latency_and_priming():
    s = Sensors(quiet(rate_hz=1.0, latency_s=0.25), DT, 30.0, seed=1)
    rd = drive(s, 120)
    # priming: at engage the sensors have delivered (fixes sampled before t = 0 at the initial pose)
    assert rd[0].pos is not None and rd[0].psi is not None and rd[0].pos_t < 0.0
    # 1 Hz fixes, 0.25 s latency -> delivered 3 control periods after their sample time
    fresh = [k for k, r in enumerate(rd) if r.fresh_pos]
    assert fresh[1:6] == [3, 13, 23, 33, 43]
    for k in fresh[1:]:
        r = rd[k]
        assert r.pos_t == pytest.approx(k * DT - 0.3)
        want = truth(r.pos_t)[0]
        assert r.pos == pytest.approx((want[0], want[1]), abs=1e-12)
        assert r.fresh_hdg
    # gyro at 10 Hz, no latency: fresh every period and equal to the current heading
    assert all(r.fresh_hdg for r in rd)
    assert rd[57].psi == pytest.approx(truth(5.7)[0][2], abs=1e-12)
    c = s.counters()
    assert c["gnss_delivered"] == len(fresh) + 1  # two primed fixes delivered together at step 0


def test_noise_and_bias_statistics_and_seeding():
    cfg = sensors_from({"ideal": False, "gnss": {"rate_hz": 10.0, "latency_s": 0.0, "noise_m": 0.2,
                                                  "bias_sigma_m": 0.0}, "gyro": {"noise_deg": 0.05}})
    s = Sensors(cfg, DT, 2000.0, seed=3)
    zero = ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    s.prime(lambda t: zero)
    rd = [s.step(k, *zero) for k in range(20000)]
    p = np.array([r.pos for r in rd])
    h = np.degrees(np.array([r.psi for r in rd]))
    assert p.std(axis=0) == pytest.approx([0.2, 0.2], rel=0.03)
    assert abs(p.mean()) < 0.01
    assert h.std() == pytest.approx(0.05, rel=0.03)
    s2 = Sensors(cfg, DT, 2000.0, seed=3)
    s2.prime(lambda t: zero)
    assert [s2.step(k, *zero).pos for k in range(50)] == [r.pos for r in rd[:50]]
    s3 = Sensors(cfg, DT, 2000.0, seed=4)
    s3.prime(lambda t: zero)
    assert s3.step(0, *zero).pos != rd[0].pos


def test_gauss_markov_bias_is_stationary_with_its_correlation_time():
    rng = np.random.default_rng(7)
    Ts, tau, sig = 1.0, 20.0, 0.3
    b = gauss_markov(rng, 200000, 1, sig, tau, Ts)[:, 0]
    assert b.std() == pytest.approx(sig, rel=0.05)
    lag = int(tau / Ts)
    rho = np.corrcoef(b[:-lag], b[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1.0), abs=0.03)
    assert np.all(gauss_markov(rng, 10, 2, 0.0, tau, Ts) == 0.0)


def test_dropout_window_gives_no_fix_and_holds_the_last():
    s = Sensors(quiet(rate_hz=1.0, latency_s=0.0, dropouts=[[5.0, 15.0]]), DT, 30.0, seed=1)
    rd = drive(s, 250)
    fresh_t = [k * DT for k, r in enumerate(rd) if r.fresh_pos]
    assert not [t for t in fresh_t if 5.0 - 1e-9 <= t < 15.0 - 1e-9]
    assert any(abs(t - 15.0) < 1e-9 for t in fresh_t)
    assert rd[120].pos == rd[40].pos and rd[120].pos_t == pytest.approx(4.0)
    assert s.counters()["gnss_dropped"] == 10


def test_jumps_offset_exactly_the_fixes_in_their_window():
    s = Sensors(quiet(rate_hz=1.0, latency_s=0.0, jumps=[{"t_s": 10.0, "duration_s": 3.0, "offset_m": [50.0, -5.0]},
                                                          {"t_s": 20.5, "offset_m": [0.0, 7.0]}]), DT, 30.0, seed=1)
    rd = drive(s, 300)
    for k, r in enumerate(rd):
        if not r.fresh_pos or k == 0:
            continue
        t = k * DT
        want = truth(t)[0]
        off = (50.0, -5.0) if 10.0 - 1e-9 <= t < 13.0 - 1e-9 else ((0.0, 7.0) if abs(t - 21.0) < 1e-9 else (0.0, 0.0))
        assert r.pos == pytest.approx((want[0] + off[0], want[1] + off[1]), abs=1e-9), t
    assert s.counters()["gnss_jumped"] == 4  # three fixes of the jump, one single outlier (duration 0)


def test_gyro_wraps_and_raw_feed_differences_in_body_axes():
    s = Sensors(quiet(rate_hz=1.0, latency_s=0.0), DT, 30.0, seed=1)

    def turning(t):
        # heading through +-pi at 0.2 rad/s; velocity 1 m/s north
        return [t, 0.0, math.pi - 0.5 + 0.2 * t], [0.0, 0.0, 0.2]

    s.prime(turning)
    feed = RawFeed()
    out = []
    for k in range(60):
        rd = s.step(k, *turning(k * DT))
        assert -math.pi <= rd.psi < math.pi
        out.append((rd, feed(rd)))
    rd, (eta_in, nu_in) = out[-1]
    assert eta_in[:2] == list(rd.pos) and eta_in[2] == rd.psi
    # r by the wrapped heading difference (the heading crossed +-pi at t = 2.5 s)
    assert nu_in[2] == pytest.approx(0.2, abs=1e-9)
    # [u, v] = R(psi)^T (1, 0) m/s, psi = the latest heading when the last fix arrived (then held)
    psi = next(r.psi for r, _ in reversed(out) if r.fresh_pos)
    assert nu_in[0] == pytest.approx(math.cos(psi), abs=1e-9)
    assert nu_in[1] == pytest.approx(-math.sin(psi), abs=1e-9)
    assert wrap_pi(math.pi) == -math.pi


def test_velocity_sensor_when_on():
    cfg = sensors_from({"ideal": False, "vel": {"enabled": True, "rate_hz": 2.0, "noise_m_s": 0.0,
                                                 "noise_deg_s": 0.0}})
    s = Sensors(cfg, DT, 10.0, seed=1)
    rd = drive(s, 30)
    assert rd[0].nu is not None and [r.fresh_vel for r in rd[:11]].count(True) == 3  # k = 0, 5, 10
    assert RawFeed()(rd[12])[1] == pytest.approx(list(truth(1.0)[1]))


def test_velocity_sensor_bias_and_dropouts():
    """The log's Gauss-Markov bias (surge and sway, not yaw rate) has its std and leaves the white noise's stream as it
    was; a dropout window gives no sample and holds the last (bottom lock lost, D-SEA-2)."""
    base = {"ideal": False, "vel": {"enabled": True, "rate_hz": 5.0, "noise_m_s": 0.0, "noise_deg_s": 0.0}}
    s = Sensors(sensors_from(base), DT, 4000.0, seed=3)
    assert np.all(np.asarray(s._v_bias) == 0.0)
    biased = {**base, "vel": {**base["vel"], "bias_sigma_m_s": 0.01, "bias_tau_s": 60.0}}
    sb = Sensors(sensors_from(biased), DT, 4000.0, seed=3)
    b = np.asarray(sb._v_bias)
    assert np.std(b, axis=0) == pytest.approx([0.01, 0.01], rel=0.15)
    noisy = {**base, "vel": {**base["vel"], "noise_m_s": 0.02}}
    w0 = Sensors(sensors_from(noisy), DT, 10.0, seed=3)._v_white
    w1 = Sensors(sensors_from({**noisy, "vel": {**noisy["vel"], "bias_sigma_m_s": 0.01}}), DT, 10.0, seed=3)._v_white
    assert w0 == w1
    gap = {**base, "vel": {**base["vel"], "dropouts": [[1.0, 2.0]]}}
    sd = Sensors(sensors_from(gap), DT, 5.0, seed=1)
    rd = drive(sd, 40)
    fresh = [k for k, r in enumerate(rd) if r.fresh_vel]
    assert not [k for k in fresh if 10 <= k < 20] and 8 in fresh and 20 in fresh
    assert rd[15].nu == rd[9].nu and sd.counters()["vel_dropped"] == 5


@pytest.mark.parametrize("spec", [
    {"gnss": {"noise": 0.2}},                       # unknown key
    {"gnss": {"noise_m": -0.1}},
    {"gnss": {"rate_hz": 0.0}},
    {"gnss": {"latency_s": float("nan")}},
    {"gnss": {"dropouts": [[5.0, 4.0]]}},
    {"gnss": {"jumps": [{"duration_s": 1.0}]}},     # no t_s
    {"gnss": {"jumps": [{"t_s": 1.0, "offset_m": [1.0]}]}},
    {"gyro": {"bias_tau_s": 0.0}},
    {"vel": {"enabled": "yes"}},
    {"vel": {"bias_sigma_m_s": -0.01}},
    {"vel": {"bias_tau_s": 0.0}},
    {"vel": {"dropouts": [[3.0, 3.0]]}},
    {"ideal": 1},
    {"compass": {}},
])
def test_bad_sensor_tables_are_refused(spec):
    with pytest.raises(SensorError):
        sensors_from(spec)


def test_rate_not_a_whole_number_of_periods_is_refused():
    with pytest.raises(SensorError):
        Sensors(sensors_from({"ideal": False, "gnss": {"rate_hz": 3.0}}), DT, 10.0, seed=1)
    with pytest.raises(ScenarioError):
        load_scenario("seagoing-hs25-raw", {"sensors.gnss.noise_m": "big"})


def test_paper_path_unchanged_with_explicit_ideal_sensors():
    """Ideal sensors and measured nav written out explicitly: bit for bit the default paper path."""
    a = sim.run(load_scenario("case2-ftc-ado-ads-kchi-half", {"duration_s": 20.0}))
    b = sim.run(load_scenario("case2-ftc-ado-ads-kchi-half", {"duration_s": 20.0, "sensors.ideal": True,
                                                               "controller.nav": "measured",
                                                               "waves.enabled": False}))
    assert np.array_equal(a.eta, b.eta) and np.array_equal(a.out["f_cmd_N"], b.out["f_cmd_N"])
    assert a.info["sensors"] == "ideal" and a.eta_wf is None
    np.testing.assert_array_equal(np.array(a.info["inputs"]["eta"]), a.eta)


def test_raw_fed_closed_loop_gets_the_measurements():
    """MEASURED mode with realistic sensors: the law is given exactly the sensors' held measurement (wave motion
    and noise on the LF truth), and nu from the finite difference; the run stays finite."""
    scn = load_scenario("seagoing-hs25-raw", {"duration_s": 30.0})
    r = sim.run(scn)
    eta_in = np.array(r.info["inputs"]["eta"])
    nu_in = np.array(r.info["inputs"]["nu"])
    assert r.info["sensors"] == "realistic" and r.counters["sensor_gnss_delivered"] >= 30
    # re-create the sensors of the run and feed them the logged truth: the same controller input, step by step
    s = Sensors(scn.sensors, scn.dt_s, scn.duration_s, scn.seed)
    e0 = [*scn.eta0]
    wm_eta, wm_nu = r.eta_wf, r.nu_wf
    assert wm_eta is not None and wm_nu is not None
    from holdfast_sil.environment import Environment
    from holdfast_sil.waves import WaveMotion
    env = Environment(scn.sea, scn.duration_s + 2 * scn.dt_s, scn.dt_s / scn.n_sub / 2.0, scn.seed)
    wm = WaveMotion.from_environment(env)

    def pre(ts):
        ew, vw = wm.at(ts, e0[2])
        return [e0[i] + ew[i] for i in range(3)], [scn.nu0[i] + vw[i] for i in range(3)]

    s.prime(pre)
    feed = RawFeed()
    for k in range(len(r.t)):
        tot = r.eta[k] + wm_eta[k]
        nut = r.nu[k] + wm_nu[k]
        e_in, n_in = feed(s.step(k, list(tot), list(nut)))
        np.testing.assert_allclose(eta_in[k], e_in, rtol=0, atol=1e-12)
        np.testing.assert_allclose(nu_in[k], n_in, rtol=0, atol=1e-12)
    # what the law got is not the truth: wave motion and noise, a velocity noisier than the hull's
    assert np.abs(eta_in[:, :2] - r.eta[:, :2]).max() > 0.2
    assert np.std(nu_in[:, 0]) > 3 * np.std(r.nu[:, 0])
    assert np.all(np.isfinite(r.eta)) and set(np.unique(r.status)) <= {0, -5}


def test_frozen_and_invalid_windows():
    cfg = sensors_from({"ideal": False, "gnss": {"noise_m": 0.0, "bias_sigma_m": 0.0, "latency_s": 0.0,
                                                  "frozen": [[5.0, 8.0]], "invalid": [[12.0, 14.0]]},
                        "gyro": {"noise_deg": 0.0, "invalid": [[3.0, 3.2]]}})
    s = Sensors(cfg, DT, 30.0, seed=1)
    rd = drive(s, 200)
    # stuck receiver: the fix of t = 4 s again at t = 5, 6, 7 s (fresh time stamps), moving again at 8 s
    for k in (50, 60, 70):
        assert rd[k].fresh_pos and rd[k].pos == rd[40].pos and rd[k].pos_t == pytest.approx(k * DT)
    assert rd[80].pos == pytest.approx(tuple(truth(8.0)[0][:2]))
    assert all(math.isnan(x) for x in rd[120].pos) and all(math.isnan(x) for x in rd[130].pos)
    assert not any(math.isnan(x) for x in rd[140].pos)
    assert math.isnan(rd[30].psi) and math.isnan(rd[31].psi) and not math.isnan(rd[32].psi)
    c = s.counters()
    assert (c["gnss_frozen"], c["gnss_invalid"], c["gyro_invalid"]) == (3, 2, 2)
    # the raw feed passes the NaN on in eta and keeps its held velocity
    feed = RawFeed()
    out = [feed(r) for r in rd]
    assert math.isnan(out[120][0][0]) and all(math.isfinite(x) for x in out[140][1])
    with pytest.raises(SensorError):
        sensors_from({"gyro": {"frozen": [[2.0, 1.0]]}})


def test_invalid_fixes_are_refused_by_the_core_and_counted():
    """Raw-fed NaN fixes: the core refuses those steps (DP_ERR_NANINF, counted, safe command) and the hull
    never sees a NaN; the loop goes on after the window."""
    r = sim.run(load_scenario("seagoing-hs25-raw", {"duration_s": 20.0, "sensors.gnss.invalid": [[5.0, 7.0]]}))
    bad = r.status == -2
    assert bad.sum() == 20                      # fixes of 5 s and 6 s, each held for one second
    assert r.counters["n_rej_naninf"] == 20 and r.counters["sensor_gnss_invalid"] == 2
    assert np.all(np.isfinite(r.eta)) and np.all(np.isfinite(r.out["f_cmd_N"]))
    assert np.all(r.status[r.t > 7.5] != -2)
