"""On a real SocketCAN vcan0 inside the test VM (make test-vcan; tools/vm/vm-run runs tests/vm/run-tests.sh).

(a) the in-process node (cffi) over vcan0 with the SIL ship, lockstep: the same run as over python-can's virtual
    bus, bit for bit (the handshake makes the kernel bus deterministic), with the paper's sensors and with the
    estimator in the node at sea;
(b) holdfastd as its own process over vcan0 + UDP MAVLink, real time: it holds the ship on station, a ground
    station downloads the parameters, changes a gain and moves the setpoint, a drive stops answering mid-run,
    and on SIGTERM every thruster gets a zero-thrust command;
(c) everything (b) put on vcan0, captured by candump (can-utils), decodes with cantools against the DBC with
    good CRCs and gap-free alive counters.

Python runs 15-40 times slower here than on the host: runs are short, every wait is a handshake with a timeout.
"""

from __future__ import annotations

import math
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from holdfast_sil import scenario, sim
from holdfast_sil.transport import DaemonLink, WireFault, WireLink, WirePlan
from holdfast_sil.transport.thruster_drive import CMD_ID0, FB_ID0, NODE_STATUS_ID, crc8_j1850, load_dbc
from pymavlink.dialects.v20 import common as mav2

ETA0 = [10.0, 10.0, 10.0]


def station(duration_s: float, sea: str = "2") -> scenario.Scenario:
    return scenario.build({"name": "vm-station", "duration_s": duration_s, "seed": 3, "physics_hz": 50.0,
                           "initial": {"eta": ETA0}, "setpoint": {"eta_d": ETA0}, "sea": {"case": sea},
                           "thrusters": {"apply": "thrusters"}})


def test_a_inprocess_node_over_vcan0_equals_virtual():
    scn = station(15.0)
    runs = {}
    for kind in ("virtual", "socketcan"):
        link = WireLink(scn.ctrl_cfg, len(scn.specs), "double", can_kind=kind,
                        channel="vcan0" if kind == "socketcan" else None)
        try:
            t0 = time.monotonic()
            runs[kind] = (sim.run(scn, link=link), link.counters(), time.monotonic() - t0)
        finally:
            link.close()
    (rv, cv, wv), (rs, cs, ws) = runs["virtual"], runs["socketcan"]
    e = rs.error()
    print(f"\n(a) cffi node over vcan0: {scn.duration_s:g} s in {ws:.1f} s (virtual {wv:.1f} s); "
          f"max position error {np.hypot(e[:, 0], e[:, 1]).max():.3f} m")
    assert np.array_equal(rs.eta, rv.eta) and np.array_equal(rs.out["f_cmd_N"], rv.out["f_cmd_N"])
    assert cs["drive_cmd_ok"] == cv["drive_cmd_ok"] > 0 and cs["node_mode"] == 1
    assert cs["drive_cmd_crc"] == 0 and all(cs[f"node_thr{i}_n_fb_crc"] == 0 for i in range(4))


def test_a_wave_filter_through_the_node_over_vcan0_equals_virtual():
    """The estimator in the node at sea (seagoing-hs25-est: the sensors' samples sent as they are delivered): the
    kernel bus gives the bits of python-can's virtual bus."""
    scn = scenario.load_scenario("seagoing-hs25-est", {"duration_s": 30.0})
    runs = {}
    for kind in ("virtual", "socketcan"):
        link = WireLink(scn.ctrl_cfg, len(scn.specs), "double", can_kind=kind,
                        channel="vcan0" if kind == "socketcan" else None)
        try:
            runs[kind] = (sim.run(scn, link=link), link.counters(), int(link.node.node.ctrl.nav.n_accepted[0]))
        finally:
            link.close()
    (rv, cv, av), (rs, cs, as_) = runs["virtual"], runs["socketcan"]
    assert cs["drive_cmd_ok"] == cv["drive_cmd_ok"] > 0
    print(f"\n(a) WAVE_FILTER through the node over vcan0: {as_} fixes taken by the estimator")
    assert np.array_equal(rs.eta, rv.eta) and np.array_equal(rs.out["eta_hat"], rv.out["eta_hat"])
    assert as_ == av >= 30 and cs["node_mode"] == 1 and cs["node_n_nav_rejected"] == 0


def _can_receivers() -> int:
    return sum(1 for ln in Path("/proc/net/can/rcvlist_all").read_text().splitlines()
               if ln.strip().startswith("vcan0 "))


@pytest.fixture(scope="module")
def daemon_run(tmp_path_factory):
    """One real-time run of holdfastd with a GCS session and a drive failure, candump recording the bus."""
    tmp = tmp_path_factory.mktemp("vcan")
    dump_path = tmp / "candump.log"
    before = _can_receivers()
    dump_fh = open(dump_path, "w")  # noqa: SIM115 - closed below
    dump = subprocess.Popen(["candump", "-L", "vcan0"], stdout=dump_fh, stderr=subprocess.STDOUT)
    t_end = time.monotonic() + 30.0
    while _can_receivers() <= before:  # handshake: candump's socket is on vcan0
        assert dump.poll() is None and time.monotonic() < t_end, "candump did not open vcan0"
        time.sleep(0.01)
    scn = station(30.0, sea="1")
    target = (10.5, 10.0, math.radians(10.0))
    seen: dict[str, object] = {}
    plan = WirePlan([WireFault("thruster_silent", 20.0, None, thruster=3)])
    link = DaemonLink(scn.ctrl_cfg, len(scn.specs), "double", program="holdfastd", can_kind="socketcan",
                      channel="vcan0", plan=plan, step_setpoint=False)  # GCS moves at SP_SPEED
    try:
        gcs = link.attach_gcs()

        def script(t: float) -> None:
            gcs.poll()
            if abs(t - 0.5) < 1e-6:
                gcs.request_params()
            elif abs(t - 6.0) < 1e-6:
                seen["type"] = None if gcs.heartbeat is None else int(gcs.heartbeat.type)
                seen["params"], seen["param_count"] = len(gcs.params), gcs.param_count
                seen["k1x"] = gcs.params["LAW_K1_X"].value if "LAW_K1_X" in gcs.params else None
                gcs.set_param("LAW_K1_X", 0.06)
                gcs.reposition(*target)
            elif abs(t - 9.0) < 1e-6:
                seen["k1x_echo"] = gcs.params["LAW_K1_X"].value
                seen["ack"] = gcs.ack_for(mav2.MAV_CMD_DO_REPOSITION)

        link.on_period = script
        t0 = time.monotonic()
        res = sim.run(scn, link=link)
        wall = time.monotonic() - t0
        stats = link.stop(signal.SIGINT)  # the operator's Ctrl-C, in AUTO under thrust
        seen["texts"] = list(gcs.statustexts) + list(link.world.op.statustexts)
        counters = link.counters()
        drives = [(d.enable, d.f_sp_N, d.last_counter) for d in link.world.drives.drives]
    finally:
        link.close()
        dump.terminate()
        dump.wait(timeout=10)
        dump_fh.close()
    return {"res": res, "wall": wall, "stats": stats, "seen": seen, "counters": counters, "drives": drives,
            "target": target, "dump": dump_path.read_text().splitlines(), "late": link.late,
            "periods": link.k, "max_late_s": link.max_late_s, "daemon_lifetime_s": link.lifetime_s}


def test_b_holdfastd_holds_station_and_serves_the_gcs(daemon_run):
    r = daemon_run
    res, seen, st = r["res"], r["seen"], r["stats"]
    e = res.eta - np.array(r["target"])
    d = np.hypot(e[:, 0], e[:, 1])
    fault = res.t >= 20.0
    settled = (res.t >= 15.0) & (res.t < 20.0)
    print(f"\n(b) holdfastd over vcan0: {res.t[-1]:g} s in {r['wall']:.1f} s, late periods {r['late']} of "
          f"{r['periods']} (max {r['max_late_s'] * 1e3:.0f} ms); daemon ticks {st['ticks']}, overruns "
          f"{st['overruns']}, max work {st['max_work_us']:.0f} us, max lateness {st['max_late_us']:.0f} us; "
          f"error to the moved setpoint 15-20 s max {d[settled].max():.3f} m, after THR4 failed (20-30 s) "
          f"max {d[fault].max():.3f} m")
    assert seen["type"] == mav2.MAV_TYPE_SURFACE_BOAT
    assert seen["params"] == seen["param_count"] > 0
    assert seen["k1x"] == pytest.approx(0.055, rel=1e-6) and seen["k1x_echo"] == pytest.approx(0.06, rel=1e-6)
    assert seen["ack"] == mav2.MAV_RESULT_ACCEPTED
    assert d[settled].max() < 0.4 and d[fault].max() < 0.6
    # "mode" is the mode the daemon was in when told to stop (AUTO); dp_node_stop then leaves it in STANDBY
    assert st["node"]["mode"] == 1 and st["node"]["n_param_set_rejected"] == 0
    assert st["node"]["mode_after_stop"] == 0
    assert st["node"]["n_param_set_ok"] == 1  # the GCS's gain (step_setpoint=False: no set-up writes)
    # deadline accounting (not a speed requirement: TCG on a shared host may overrun): every period of the
    # daemon's life is either a tick or a counted missed deadline
    periods = r["daemon_lifetime_s"] / st["period_s"]
    assert abs(st["ticks"] + st["missed"] - periods) <= 5, (st["ticks"], st["missed"], periods)
    assert st["thrusters"][3]["available"] == 0 and st["thrusters"][3]["reason"] == 2  # THR4: feedback timeout
    assert any("THR4 unavailable" in t for _, t in seen["texts"])
    assert r["late"] <= 0.25 * r["periods"]  # the world kept (roughly) real time, so the run means something
    # SIGTERM: every drive's last accepted command is disabled, zero thrust
    assert st["stop_frames"] == 4
    assert all(not en and f == 0.0 for en, f, _ in r["drives"][:3])


LINE = re.compile(r"^\((\d+\.\d+)\) vcan0 ([0-9A-F]{3})#([0-9A-F]*)$")


def test_c_candump_capture_decodes_with_cantools(daemon_run):
    db = load_dbc()
    frames = []
    for ln in daemon_run["dump"]:
        m = LINE.match(ln.strip())
        assert m, f"unexpected candump line {ln!r}"
        frames.append((int(m.group(2), 16), bytes.fromhex(m.group(3))))
    ids = {fid for fid, _ in frames}
    assert ids <= {NODE_STATUS_ID, *range(CMD_ID0, CMD_ID0 + 4), *range(FB_ID0, FB_ID0 + 4)}
    last: dict[int, int] = {}
    n_by_id: dict[int, int] = {}
    for fid, data in frames:
        assert len(data) == 8 and data[0] == crc8_j1850(fid, data)
        sig = db.decode_message(fid, data)
        c = int(sig["COUNTER"])
        if fid in last:
            assert c == (last[fid] + 1) % 16, f"id {fid:#x}: counter {last[fid]} -> {c} (vcan0 lost nothing)"
        last[fid] = c
        n_by_id[fid] = n_by_id.get(fid, 0) + 1
    print(f"\n(c) candump: {len(frames)} frames decoded, per id: " +
          ", ".join(f"{k:#x}: {v}" for k, v in sorted(n_by_id.items())))
    # the node's last word to every thruster: disabled, zero thrust (holdfastd's SIGINT path); just before it,
    # the healthy thrusters were enabled and (at least one) pushing
    before = []
    for k in range(4):
        cmds = [d for fid, d in frames if fid == CMD_ID0 + k]
        sig = db.decode_message(CMD_ID0 + k, cmds[-1])
        assert sig["ENABLE"] == 0 and sig["THRUST_SP"] == 0
        if k < 3:
            before.append(db.decode_message(CMD_ID0 + k, cmds[-2]))
    assert all(b["ENABLE"] == 1 for b in before) and max(b["THRUST_SP"] for b in before) > 0
    # the node status says AUTO in the run, and the failed drive (THR4) fell silent
    st = [db.decode_message(NODE_STATUS_ID, d) for fid, d in frames if fid == NODE_STATUS_ID]
    assert any(s["MODE"] == 1 for s in st) and st[-1]["AVAIL_MASK"] == 0b0111
    assert n_by_id[FB_ID0 + 3] < n_by_id[FB_ID0]


def test_d_holdfastd_runs_the_estimator_at_sea_switched_on_by_parameters():
    """holdfastd, built MEASURED (config/holdfast.toml), runs seagoing-hs25-est: the scenario's estimator set
    reaches it as node parameters (EST_MODE last, transport/params.py), the world sends each sensor sample once
    as it is delivered, and the daemon's estimator takes one fix per GNSS sample."""
    scn = scenario.load_scenario("seagoing-hs25-est", {"duration_s": 40.0})
    link = DaemonLink(scn.ctrl_cfg, len(scn.specs), "double", program="holdfastd", can_kind="socketcan",
                      channel="vcan0", node_params=sim.node_lag_params(scn))
    try:
        assert list(link.params)[-1] == "EST_MODE" and link.params["EST_MODE"] == 1.0
        assert link.params["EST_LAG_POS_MS"] == 200.0
        res = sim.run(scn, link=link)
        stats = link.stop(signal.SIGTERM)
    finally:
        link.close()
    fixes = int(np.count_nonzero(np.asarray(res.info["inputs"]["meas_flags"]) & 1))
    e = res.error()
    d = np.hypot(e[:, 0], e[:, 1])
    est = stats["nav_est"]
    print(f"\n(d) holdfastd with its estimator over vcan0: {fixes} fixes sent, {est['n_accepted_pos']} taken, "
          f"late periods {link.late} of {link.k}; max LF position error {d.max():.2f} m")
    assert est["mode"] == 1 and est["n_rejected_pos"] == 0
    # every fix once (plus those of the engage periods, the ship held), none twice per 10 Hz tick
    assert fixes <= est["n_accepted_pos"] <= fixes + link.n_engage_periods
    assert stats["node"]["mode"] == 1 and stats["node"]["n_nav_stale_ticks"] == 0
    assert stats["node"]["n_param_set_rejected"] == 0 and stats["node"]["n_param_set_ok"] == len(link.params)
    assert d.max() < 3.0                      # on station (in process: 1.77 m over these 40 s; docs/node.md)
    assert link.late <= 0.25 * link.k


def test_e_holdfastd_takes_the_sensors_as_nmea_at_sea():
    """The same, with the GNSS and the gyrocompass sending NMEA 0183 (GGA, HDT by pynmeagps) as UDP datagrams to
    holdfastd's --nmea-udp port: its parser accepts every sentence and the estimator takes one fix per GGA."""
    scn = scenario.load_scenario("seagoing-hs25-est", {"duration_s": 40.0})
    link = DaemonLink(scn.ctrl_cfg, len(scn.specs), "double", program="holdfastd", can_kind="socketcan",
                      channel="vcan0", node_params=sim.node_lag_params(scn), nav_protocol="nmea")
    try:
        res = sim.run(scn, link=link)
        stats = link.stop(signal.SIGTERM)
        sent = (link.world.nmea.n_gga, link.world.nmea.n_hdt)
    finally:
        link.close()
    fixes = int(np.count_nonzero(np.asarray(res.info["inputs"]["meas_flags"]) & 1))
    e = res.error()
    d = np.hypot(e[:, 0], e[:, 1])
    u, est = stats["nmea"]["udp"], stats["nav_est"]
    print(f"\n(e) holdfastd on NMEA over UDP: {sent[0]} GGA + {sent[1]} HDT sent, {u['accepted']} accepted, "
          f"{est['n_accepted_pos']} fixes taken by the estimator; max LF position error {d.max():.2f} m")
    # every sentence holdfastd read was accepted; the last period's (one HDT, a GGA in a fix period) may still be
    # in its socket when SIGTERM stops it (measured once: 457 of 458 read, all accepted)
    assert u["sentences"] == u["accepted"] and sum(sent) - 2 <= u["sentences"] <= sum(sent)
    assert stats["nmea"]["node_refused"] == 0
    assert est["mode"] == 1 and fixes - 1 <= est["n_accepted_pos"] <= fixes + link.n_engage_periods
    assert stats["node"]["mode"] == 1 and stats["node"]["n_nav_stale_ticks"] == 0
    assert d.max() < 3.0
    assert link.late <= 0.25 * link.k
