"""The core's navigation estimator (WAVE_FILTER) in the node, closed loop over the wire (transport ``virtual``):
the world sends each sensor sample once, as it is delivered (a GLOBAL_POSITION_INT per 1 Hz GNSS fix, an ATTITUDE
per 10 Hz heading, by pymavlink; or, as ship sensors speak, a GGA on the GNSS's NMEA 0183 line and an HDT on the
gyrocompass's, by pynmeagps), the thrusters' feedback as CAN frames, and the ship moves on the commands that came
back over CAN (docs/node.md "The navigation estimator in the node", docs/sil.md "At sea").

What a fault does to the vessel through the node: a 10 s GNSS dropout and a 50 m GNSS jump, each against the same
run in process (the core called directly with the sensors' own samples and lags).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from holdfast_sil import metrics, sim
from holdfast_sil.link import make_link
from holdfast_sil.scenario import load_scenario

MEAS_POS = 1 << 0                                                  # dp_ctrl.h meas_flags
ALARM_NAV_STALE, ALARM_NAV_TIMEOUT = 1 << 0, 1 << 1                # dp_node.h
ALARM_NAV_JUMP, ALARM_NAV_FROZEN, ALARM_NAV_DR, ALARM_EST_STALE = 1 << 10, 1 << 11, 1 << 12, 1 << 14
MODE_STANDBY, MODE_AUTO = 0, 1


@dataclass
class WireRun:
    r: Any                  # sim.Result
    t: np.ndarray           # node state after the period at t
    alarms: np.ndarray
    mode: np.ndarray
    acc_pos: np.ndarray     # the estimator's accepted GNSS fixes (dp_nav_t.n_accepted[DP_NAV_POS])
    counters: dict[str, int]
    gate_rejected: int      # fixes the estimator's own gate refused
    node_rejected: int      # nav samples the node refused (its jump gate)
    texts: list[str]        # the STATUSTEXTs the operator received

    @property
    def fresh(self) -> np.ndarray:
        """The periods the world delivered a GNSS fix in."""
        return (np.asarray(self.r.info["inputs"]["meas_flags"], dtype=np.uint32) & MEAS_POS) != 0

    def fixes(self, t0: float, t1: float) -> int:
        return int(np.count_nonzero(self.fresh & (self.r.t > t0) & (self.r.t <= t1)))

    def accepted(self, t0: float, t1: float) -> int:
        """Fixes the estimator took after the periods in (t0, t1]."""
        return int(self.acc_pos[np.searchsorted(self.t, t1)] - self.acc_pos[np.searchsorted(self.t, t0)])

    def edges(self, bit: int) -> list[tuple[float, bool]]:
        on = (self.alarms & bit) != 0
        idx = np.nonzero(np.diff(on.astype(int)))[0] + 1
        return [(float(self.t[i]), bool(on[i])) for i in idx]


def _wire(name: str, duration_s: float, protocol: str = "mavlink", **link_kw: Any) -> WireRun:
    """A closed-loop run through the node (transport virtual) with the wire options link_kw (plan, nav_sources,
    ref_bias), logging the node's alarms, mode and the estimator's fixes after every period."""
    if sim.wave_filter_unavailable() is not None:
        pytest.fail(sim.wave_filter_unavailable() or "")
    scn = load_scenario(name, {"duration_s": duration_s})
    # the sensors' latencies as node parameters (EST_LAG_*), as sim.run gives a wire link it makes itself
    link: Any = make_link("virtual", scn.ctrl_cfg, len(scn.specs), node_params=sim.node_lag_params(scn),
                          nav_protocol=protocol, **link_kw)
    rows: list[tuple[float, int, int, int]] = []
    node = link.node

    def period(t: float) -> None:  # called before the period at t: the node as the period at t - dt left it
        rows.append((t - link.dt_s, node.alarms, node.mode, int(node.node.ctrl.nav.n_accepted[0])))

    link.on_period = period
    try:
        r = sim.run(scn, link=link)
        period(r.t[-1] + link.dt_s)
        nav = node.node.ctrl.nav
        gate, rej = int(nav.n_rejected[0]), int(node.node.n_nav_rejected)
        texts = [t for _, t in link.world.op.statustexts]
        if protocol == "nmea":  # every sentence the world wrote was a good one: the node's parsers took them all
            for p in node.nmea:
                assert int(p.n_accepted) == int(p.n_sentences) > 0
    finally:
        link.close()
    a = np.array(rows)
    return WireRun(r, a[1:, 0], a[1:, 1].astype(np.uint32), a[1:, 2].astype(int), a[1:, 3].astype(int),
                   dict(r.counters), gate, rej, texts)


#: the nav sensors' protocol: MAVLink (a GNSS/AHRS gateway) or NMEA 0183 (GGA and HDT, what ship sensors speak)
PROTOCOLS = pytest.mark.parametrize("protocol", ["mavlink", "nmea"])


def _indices(r: Any) -> tuple[float, float, float]:
    m = metrics.at_sea_of(r)
    return m["footprint_p95_m"], m["heading_p95_deg"], m["estimate_err_p95"][0]


def _lf_radius(r: Any) -> np.ndarray:
    e = r.error()
    return np.hypot(e[:, 0], e[:, 1])


def _common(w: WireRun) -> None:
    """AUTO every period, never a held tick or a refused step, and no dead reckoning handed to the estimator."""
    assert np.all(w.mode == MODE_AUTO)
    assert np.all(w.r.status == 0)
    assert w.counters["node_n_nav_stale_ticks"] == 0
    assert not np.any(w.alarms & (ALARM_NAV_STALE | ALARM_NAV_TIMEOUT | ALARM_NAV_DR))
    assert w.counters["drive_cmd_stale"] == 0


@PROTOCOLS
def test_through_the_node_each_sample_reaches_the_estimator_once_and_the_ship_holds_as_in_process(
        protocol: str) -> None:
    w = _wire("seagoing-hs25-est", 250.0, protocol)
    _common(w)
    # real sensors never repeat a fix: no frozen run declared (the node judges repeats as frozen in WAVE_FILTER)
    assert not np.any(w.alarms & (ALARM_EST_STALE | ALARM_NAV_JUMP | ALARM_NAV_FROZEN))
    # one GLOBAL_POSITION_INT per fix: the estimator takes every fix once, not the 10 Hz tick's copy of it
    n_fix = w.fixes(100.0, 200.0)
    assert n_fix == 100
    assert w.accepted(100.0, 200.0) == n_fix
    assert w.gate_rejected == 0 and w.node_rejected == 0
    # the same sea, sensors and law in process: the wire (1e-7 deg positions, float32 heading, lag 0 at the node)
    # moves the indices little
    fp_w, hd_w, est_w = _indices(w.r)
    fp_i, hd_i, est_i = _indices(sim.run(load_scenario("seagoing-hs25-est", {"duration_s": 250.0})))
    assert abs(fp_w - fp_i) <= 0.15 * fp_i, (fp_w, fp_i)
    assert abs(hd_w - hd_i) <= 0.15 * hd_i, (hd_w, hd_i)
    assert abs(est_w - est_i) <= 0.15 * est_i, (est_w, est_i)


@PROTOCOLS
def test_through_the_node_a_gnss_dropout_is_bridged_with_the_alarm_and_no_jump(protocol: str) -> None:
    w = _wire("seagoing-hs25-dropout-est", 260.0, protocol)      # dropout 200-210 s
    _common(w)
    assert not np.any(w.alarms & ALARM_NAV_FROZEN)
    r = w.r
    stale_s = float(r.scenario.ctrl_cfg["nav"]["stale_pos_s"])
    lag_s = sim.node_lag_params(r.scenario)["EST_LAG_POS_MS"] / 1e3   # the fix's age when it reached the node
    t_sent = float(r.t[w.fresh & (r.t < 200.0)].max())  # the period the last fix before the gap went out
    t_last = t_sent - lag_s                               # when it was taken
    assert w.fixes(200.0, 210.0) == 0
    assert w.accepted(t_sent, 210.0) == 0                # nothing took the fixes' place
    edges = w.edges(ALARM_EST_STALE)
    assert len(edges) == 2 and edges[0][1] and not edges[1][1], edges
    assert t_last + stale_s - 1e-6 <= edges[0][0] <= t_last + stale_s + 0.2 + 1e-6, (edges, t_last)
    assert 210.0 < edges[1][0] < 214.0, edges            # re-acquired on the third fix after the gap
    # the ship: through the gap and the recovery about as in process, and the estimate does not jump on recovery
    rad_w = _lf_radius(r)
    r_i = sim.run(load_scenario("seagoing-hs25-dropout-est", {"duration_s": 260.0}))
    win = (r.t >= 200.0) & (r.t < 230.0)
    assert rad_w[win].max() <= _lf_radius(r_i)[win].max() + 0.3, (rad_w[win].max(), _lf_radius(r_i)[win].max())
    step = np.hypot(*np.diff(np.asarray(r.out["eta_hat"])[:, :2], axis=0).T)
    ts = r.t[1:]
    before = step[(ts > 100.0) & (ts < 195.0)].max()
    assert step[(ts > 210.0) & (ts < 216.0)].max() <= 1.5 * before, (step[(ts > 210.0) & (ts < 216.0)].max(), before)


@PROTOCOLS
def test_through_the_node_a_50m_gnss_jump_is_refused_and_the_ship_stays(protocol: str) -> None:
    w = _wire("seagoing-hs25-jump-est", 300.0, protocol)         # 50 m north, 250-260 s
    _common(w)
    assert not np.any(w.alarms & ALARM_NAV_FROZEN)
    r = w.r
    jumped = w.fixes(250.0 - 1e-6, 260.0 - 1e-6)
    assert jumped == 10
    # the node's jump gate refuses every jumped fix and raises NAV_JUMP for the jump's length; the estimator
    # gets none of them, nor a dead-reckoned stand-in, predicts, and says so (EST_STALE) until re-acquired
    assert w.node_rejected == jumped and w.gate_rejected == 0
    assert w.accepted(250.0, 260.0 - 1e-6) == 0
    jump = w.edges(ALARM_NAV_JUMP)
    assert len(jump) == 2 and 250.0 <= jump[0][0] <= 250.5 and 260.0 <= jump[1][0] <= 260.5, jump
    est = w.edges(ALARM_EST_STALE)
    assert len(est) == 2 and 251.0 < est[0][0] < 252.5 and 260.0 < est[1][0] < 264.0, est
    # and the ship does not follow: the LF footprint over the jump and after it within the run's own scatter
    rad = _lf_radius(r)
    calm = rad[(r.t >= 150.0) & (r.t < 250.0)]
    assert rad[(r.t >= 250.0) & (r.t < 290.0)].max() <= calm.max() + 0.5, (rad[(r.t >= 250.0)].max(), calm.max())


def test_a_node_built_measured_runs_the_estimator_set_by_parameters_as_the_configured_one() -> None:
    """What holdfastd and the board get: their built-in configuration (the paper's, MEASURED) and the scenario's
    estimator set as node parameters (transport/params.py; EST_MODE last). MAVLink parameters are float32, so the
    run is close to the node configured in double, not equal to it."""
    from holdfast_sil import config as cfgmod
    from holdfast_sil.transport.params import params_for
    scn = load_scenario("seagoing-hs25-est", {"duration_s": 250.0})
    params = params_for(scn.ctrl_cfg, cfgmod.DEFAULT_CONFIG, "the node")
    assert list(params)[-1] == "EST_MODE" and params["EST_MODE"] == 1.0
    assert {"EST_W0_X", "EST_WC_N", "EST_K4_N", "ALC_UBIAS", "THR4_ABIAS"} <= set(params)
    link: Any = make_link("virtual", cfgmod.load(cfgmod.DEFAULT_CONFIG), len(scn.specs), node_params=params)
    try:
        r_p = sim.run(scn, link=link)
        nav = link.node.node.ctrl.nav
        assert int(nav.mode) == 1 and int(nav.n_rejected[0]) == 0
        assert int(nav.n_accepted[0]) >= 250
    finally:
        link.close()
    r_c = sim.run(scn, transport="virtual")
    assert np.abs(r_p.eta - r_c.eta)[:, :2].max() < 0.2
    fp_p, hd_p, _ = _indices(r_p)
    fp_c, hd_c, _ = _indices(r_c)
    assert abs(fp_p - fp_c) <= 0.1 * fp_c and abs(hd_p - hd_c) <= 0.1 * hd_c, (fp_p, fp_c, hd_p, hd_c)
    # the same set refused as a whole if the estimator cannot take it: a w_c its injection step cannot follow
    bad = load_scenario("seagoing-hs25-est", {"config.nav.omega_c_rad_s": [0.9, 0.9, 0.9]})
    with pytest.raises(RuntimeError, match="EST_MODE"):
        make_link("virtual", cfgmod.load(cfgmod.DEFAULT_CONFIG), len(bad.specs),
                  node_params=params_for(bad.ctrl_cfg, cfgmod.DEFAULT_CONFIG, "the node"))


def test_through_the_node_a_total_nav_loss_is_bridged_and_the_fixes_are_taken_again() -> None:
    """10 s without any nav message (GNSS and gyro: the gateway's link is down). The node's monitor judges the
    returning samples against the estimator's prediction: before, its reckoning (no fix, no heading) drifted out
    of its own gate, refused every returning fix and the node went to STANDBY 30 s later (the ship 13 m off)."""
    from holdfast_sil.transport.faults import WireFault, WirePlan
    w = _wire("seagoing-hs25-est", 260.0, plan=WirePlan([WireFault("nav_dropout", 210.0, 220.0)]))
    _common(w)
    assert w.node_rejected == 0
    assert w.accepted(221.0, 260.0) >= w.fixes(221.0, 260.0) - 2        # all but the re-acquisition's
    est = (w.alarms & ALARM_EST_STALE) != 0
    assert est[(w.t > 212.5) & (w.t < 220.0)].all() and not est[w.t > 225.0].any()
    r, ref = w.r, _wire("seagoing-hs25-est", 260.0).r
    after = r.t >= 210.0
    rad, rad_ref = _lf_radius(r)[after], _lf_radius(ref)[after]
    # the gap costs position (10 s on the model alone, no heading either): measured 3.46 m against 1.50 m without
    # it over 210-260 s; 13 m before, once the node had given up
    assert rad.max() <= rad_ref.max() + 2.5, (rad.max(), rad_ref.max())


def test_through_the_node_two_references_carry_each_other_and_a_total_loss_is_bridged() -> None:
    """DP2: two GNSS references (each its own slowly varying error) into the estimator through the node's
    selection. A lost for 30 s: B carries every fix, no EST_STALE; A 50 m off for 20 s: refused by A's gate, B
    carries; both lost for 10 s: the estimator predicts (EST_STALE), both are taken again. A 1 Hz fix is not a
    stale source (before, the selection took each reference out of use every second)."""
    from holdfast_sil.transport.faults import WireFault, WirePlan
    from holdfast_sil.transport.world import RefBias
    plan = WirePlan([WireFault("nav_dropout", 100.0, 130.0, source=0),
                     WireFault("nav_offset", 160.0, 180.0, dx_m=50.0, source=0),
                     WireFault("nav_dropout", 210.0, 220.0, source=0),
                     WireFault("nav_dropout", 210.0, 220.0, source=1)])
    w = _wire("seagoing-hs25-est", 260.0, plan=plan, nav_sources=2, ref_bias=RefBias())
    _common(w)
    t, alarms = w.t, w.alarms
    quiet = (t > 20.0) & (t < 100.0)
    assert w.texts.count("nav A out of use") == 3, w.texts                 # A lost, A jumped, both lost
    assert not np.any(alarms[quiet] & (ALARM_EST_STALE | ALARM_NAV_JUMP))
    assert w.accepted(100.0, 130.0) == w.fixes(100.0, 130.0) == 30      # B alone
    assert not np.any(alarms[(t > 100.0) & (t < 130.0)] & ALARM_EST_STALE)
    assert w.accepted(160.0, 180.0) == w.fixes(160.0, 180.0) == 20      # B, while A's jump is refused
    assert np.all(alarms[(t > 161.0) & (t < 180.0)] & ALARM_NAV_JUMP)
    assert not np.any(alarms[(t > 160.0) & (t < 180.0)] & ALARM_EST_STALE)
    assert w.accepted(210.0, 220.0) == 0 and w.accepted(222.0, 260.0) >= w.fixes(222.0, 260.0) - 2
    est = (alarms & ALARM_EST_STALE) != 0
    assert est[(t > 212.5) & (t < 220.0)].all() and not est[t > 225.0].any()
    # the ship against the same two references without a fault (the sea alone takes it 3.1 m off at 180-220 s)
    r, ref = w.r, _wire("seagoing-hs25-est", 260.0, nav_sources=2, ref_bias=RefBias()).r
    rad, rad_ref = _lf_radius(r), _lf_radius(ref)
    # one reference out or jumped: as if nothing happened; both out for 10 s: measured 3.16 m against 1.58 m
    for t0, t1, margin in ((100.0, 135.0, 0.3), (160.0, 185.0, 0.3), (210.0, 260.0, 2.5)):
        win = (r.t >= t0) & (r.t < t1)
        assert rad[win].max() <= rad_ref[win].max() + margin, (t0, rad[win].max(), rad_ref[win].max())


def test_through_the_node_a_frozen_reference_is_caught_by_the_other() -> None:
    """DP2 at sea: reference A's GNSS frozen for 50 s (its last fix repeated with fresh time stamps, its gyro
    live). The selection's cross-check declares it frozen within a few fixes, B carries every fix into the
    estimator, and the ship stays as without the fault (a single frozen reference: docs/node.md, measured)."""
    from holdfast_sil.transport.faults import WireFault, WirePlan
    from holdfast_sil.transport.world import RefBias
    plan = WirePlan([WireFault("gnss_freeze", 150.0, 200.0, source=0)])
    w = _wire("seagoing-hs25-est", 230.0, plan=plan, nav_sources=2, ref_bias=RefBias())
    ref = _wire("seagoing-hs25-est", 230.0, nav_sources=2, ref_bias=RefBias()).r
    _common(w)
    t, alarms = w.t, w.alarms
    frozen = (alarms & ALARM_NAV_FROZEN) != 0
    t_on = float(t[frozen].min())
    assert 150.0 < t_on <= 154.0, t_on                                  # measured 152.3 s
    assert frozen[(t > t_on) & (t < 200.0)].all() and not frozen[t > 201.0].any()
    assert "nav A frozen" in w.texts and "nav A out of use" in w.texts
    assert not np.any(alarms[t > 20.0] & ALARM_EST_STALE)
    assert w.accepted(150.0, 200.0) == w.fixes(150.0, 200.0) == 50  # B's, every one
    win = (w.r.t >= 150.0) & (w.r.t < 210.0)
    assert _lf_radius(w.r)[win].max() <= _lf_radius(ref)[win].max() + 0.3


def test_through_the_node_a_single_frozen_reference_is_declared_at_once_and_never_engaged_on() -> None:
    """DP1 at sea: the one GNSS freezes for 50 s (its last fix repeated with fresh time stamps, the gyro live). Real
    sensors never repeat a fix, so in WAVE_FILTER the node declares the run frozen at its second repeat (it waited
    for MON_FREEZE_LONG, 20 s, while the estimator took the frozen fix as the truth and learnt a false load: 21.7 m
    off when the chain went to STANDBY, 32 m at most). The estimator then predicts on an unspoilt model
    (EST_STALE), the hold / STANDBY chain runs, and the operator's re-engage is refused while the fix stays frozen
    (before, STANDBY followed the stream and took the frozen fix again)."""
    from holdfast_sil.transport.faults import WireFault, WirePlan
    w = _wire("seagoing-hs25-est", 240.0, plan=WirePlan([WireFault("gnss_freeze", 150.0, 200.0)]))
    t, alarms, mode = w.t, w.alarms, w.mode
    frozen = (alarms & ALARM_NAV_FROZEN) != 0
    t_frozen = float(t[frozen].min())
    assert 150.0 < t_frozen <= 152.5, t_frozen                                 # measured 151.2 s
    assert frozen[(t > t_frozen) & (t < 200.0)].all() and not frozen[t > 201.5].any()
    assert w.accepted(150.0, 200.0) <= 1                                        # the first repeat at most
    est = (alarms & ALARM_EST_STALE) != 0
    assert est[(t > t_frozen + 1.5) & (t < 200.0)].all()
    # AUTO on the model through EST_MAX_MS (30 s), then STANDBY; no engage on the frozen fix; AUTO once it lives
    t_standby = float(t[(mode == MODE_STANDBY) & (t > 150.0)].min())
    assert 180.0 < t_standby < 185.0, t_standby                                # measured 182.3 s
    assert np.all(mode[(t >= t_standby) & (t < 200.0)] == MODE_STANDBY)
    assert np.all(mode[t > 202.0] == MODE_AUTO)
    assert w.counters["op_reengage"] == 1
    rad = _lf_radius(w.r)
    # measured 7.6 m when the chain gave up (21.7 m before); STANDBY then drifts with the 2 kn current
    assert rad[(w.r.t >= 150.0) & (w.r.t <= t_standby)].max() < 10.0, rad[(w.r.t <= t_standby)].max()
    assert rad[w.r.t >= 150.0].max() < 30.0


def test_through_the_node_the_monitor_never_refuses_what_the_estimator_takes_back() -> None:
    """Hs 4 m, a 20 s GNSS dropout (seed 56) through the node: the node's monitor, anchored on the drifted
    estimate, judges the returning fixes with a gate no tighter than the estimator's own (its catch-up gate
    included). Before, its own gate (2 m + 0.1 m/s) refused all twelve returning fixes, the chain went to STANDBY
    31 s after the gap began and the ship was 20 m off before the operator re-engaged."""
    scn = load_scenario("seagoing-hs40-est", {"duration_s": 300.0, "seed": 56,
                                              "sensors.gnss.dropouts": [[200.0, 220.0]]})
    link: Any = make_link("virtual", scn.ctrl_cfg, len(scn.specs), node_params=sim.node_lag_params(scn))
    node = link.node
    try:
        r = sim.run(scn, link=link)
        rejected = int(node.node.n_nav_rejected)
        stale_end = (node.alarms & ALARM_EST_STALE) != 0
    finally:
        link.close()
    assert rejected == 0
    assert r.counters["op_reengage"] == 0 and not stale_end and np.all(r.status == 0)
    rad = _lf_radius(r)
    assert rad[r.t > 200.0].max() < 16.0, rad[r.t > 200.0].max()           # measured 12.6 m (20.0 m before)
