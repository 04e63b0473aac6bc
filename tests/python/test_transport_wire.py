"""The SIL ship held by the compiled node over the wire.

What goes over the wire is decoded on the world side by independent implementations (cantools for the DBC,
pymavlink for MAVLink), and what the thrusters execute is what the drives decoded. Checked here:

* lockstep over python-can ``virtual`` + in-memory MAVLink: the node holds the ship as the directly called core
  does (the wire adds quantisation only), deterministically, and a ground station sees a surface boat, downloads
  the parameters, changes a gain, moves the setpoint, and the ship goes there;
* faults on the wire (a drive that stops answering, 20 % CAN loss, corrupted frames, a 5 s nav dropout, MAVLink
  garbage, an out-of-range parameter write), one test body per fault run on every transport of the table that
  carries wire faults (wire_cases.HOST_WIRE_TRANSPORTS: ``virtual`` in process, ``udp-multicast`` with the node
  in its own process, in real time, in a private network namespace; the SocketCAN ones run in the test VM):
  the ship stays on station where physics allows and the node says what happened (counters, STATUSTEXT). The
  position errors are printed for the record (pytest -s).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from holdfast_sil import scenario, sim
from holdfast_sil.link import TRANSPORTS
from holdfast_sil.transport import WireLink, WirePlan
from holdfast_sil.transport.world import run_node_params
from pymavlink.dialects.v20 import common as mav2
from wire_cases import CASES, HOST_WIRE_TRANSPORTS, T_FAULT_S, Run, run, station


def run_wire(scn: scenario.Scenario, plan: WirePlan | None = None, script=None, **kw):
    link = WireLink(scn.ctrl_cfg, len(scn.specs), "double", can_kind="virtual", plan=plan, **kw)
    try:
        if script is not None:
            link.on_period = lambda t: script(link, t)
        res = sim.run(scn, link=link)
        return res, link.counters(), list(link.world.op.statustexts), link
    finally:
        link.close()


def horiz_err(res) -> np.ndarray:
    e = res.error()
    return np.hypot(e[:, 0], e[:, 1])


@pytest.fixture(scope="module")
def baseline():
    """Fault-free 90 s station keeping in sea state 2 over the virtual wire."""
    res, _, _, _ = run_wire(station())
    return res, horiz_err(res)


def test_wire_matches_the_direct_core(baseline):
    scn = station()
    direct = sim.run(scn)
    res, _ = baseline
    d = np.abs(res.eta - direct.eta)
    print(f"\nwire vs direct core, 90 s sea state 2: max |dx| {d[:, 0].max():.3f} m, |dy| {d[:, 1].max():.3f} m,"
          f" |dpsi| {math.degrees(d[:, 2].max()):.3f} deg")
    assert d[:, 0].max() < 0.1 and d[:, 1].max() < 0.1 and d[:, 2].max() < math.radians(0.2)
    assert horiz_err(res)[res.t > 10].max() < 0.5


def test_lockstep_over_virtual_is_deterministic():
    scn = station(20.0)
    a, ca, _, _ = run_wire(scn)
    b, cb, _, _ = run_wire(scn)
    assert np.array_equal(a.eta, b.eta) and ca == cb


def test_commands_are_what_the_drives_decoded():
    res, c, _, _ = run_wire(station(20.0))
    # every command frame the node sent was accepted by its drive, none refused, and the node saw every feedback
    n_thr = 4
    assert c["drive_cmd_ok"] == c["drive_node_status"] * n_thr
    assert c["drive_cmd_crc"] == c["drive_cmd_len"] == c["drive_cmd_stale"] == c["drive_cmd_range"] == 0
    for i in range(n_thr):
        assert c[f"node_thr{i}_n_fb_ok"] == c["drive_fb_sent"] // n_thr
        assert c[f"node_thr{i}_n_fb_crc"] == c[f"node_thr{i}_n_fb_seq"] == 0
    # thrust commands respect the DBC resolution (5 N) and the thruster limit
    f = res.out["f_cmd_N"]
    assert np.all(f >= 0) and np.all(f <= 65e3) and np.allclose(f / 5.0, np.round(f / 5.0))


def test_ground_station_session():
    """A pymavlink GCS: heartbeat, parameter download, a gain change, a setpoint move; the ship goes there."""
    scn = station(200.0, sea="1")
    target = (15.0, 12.0, math.radians(10.0))
    seen: dict[str, object] = {}
    gcs_box: list = []

    def script(link, t):
        if not gcs_box:
            gcs_box.append(link.attach_gcs())
        g = gcs_box[0]
        g.poll()
        if abs(t - 0.5) < 1e-6:
            g.send_heartbeat()
            g.request_params()
        elif abs(t - 6.0) < 1e-6:
            seen["type"] = g.heartbeat.type if g.heartbeat else None
            seen["mode"] = g.mode
            seen["n_params"] = len(g.params)
            seen["param_count"] = g.param_count
            seen["k1x"] = g.params["LAW_K1_X"].value if "LAW_K1_X" in g.params else None
            g.set_param("LAW_K1_X", 0.06)
        elif abs(t - 8.0) < 1e-6:
            seen["k1x_echo"] = g.params["LAW_K1_X"].value
            seen["k1x_node"] = link.node.param_get("LAW_K1_X")
        elif abs(t - 20.0) < 1e-6:
            g.reposition(*target)
        elif abs(t - 21.0) < 1e-6:
            seen["ack"] = g.ack_for(mav2.MAV_CMD_DO_REPOSITION)
            seen["texts"] = list(g.statustexts)

    res, c, _, link = run_wire(scn, script=script, step_setpoint=False)  # an operator moves it at SP_SPEED
    n_params = int(link.node.lib.dp_node_param_count())
    assert seen["type"] == mav2.MAV_TYPE_SURFACE_BOAT and seen["mode"] == 15  # GUIDED: engaged, setpoint set
    assert seen["param_count"] == n_params and seen["n_params"] == n_params
    assert seen["k1x"] == pytest.approx(0.055, rel=1e-6)
    assert seen["k1x_echo"] == pytest.approx(0.06, rel=1e-6) and seen["k1x_node"] == pytest.approx(0.06, rel=1e-6)
    assert seen["ack"] == mav2.MAV_RESULT_ACCEPTED
    e = res.eta - np.array(target)
    late = res.t >= 170.0
    d = np.hypot(e[late, 0], e[late, 1])
    print(f"\nGCS moved the setpoint by {math.hypot(5, 2):.2f} m at t = 20 s: error over 170-200 s max {d.max():.3f} m")
    assert d.max() < 0.5 and np.abs(e[late, 2]).max() < math.radians(1.0)
    assert c["node_n_param_set_ok"] == 1 and c["node_n_param_set_rejected"] == 0


# ---- wire faults: one body per fault, every transport that carries them ----------------------------------------


# a real-time transport's runs are on the wall clock and mostly wait: marked, so that make test-py runs them beside
# the others (tests/python/run-shards.sh)
@pytest.fixture(params=[k if TRANSPORTS[k].lockstep else pytest.param(k, marks=pytest.mark.realtime)
                        for k in HOST_WIRE_TRANSPORTS])
def kind(request: pytest.FixtureRequest) -> str:
    return str(request.param)


def faulted(kind: str, name: str) -> tuple[Run, Run | None]:
    """The case's run on the transport, and on a lockstep transport its fault-free run (deterministic, so that
    a fault with no effect is checked to the bit; a real-time run has no such reference)."""
    r = run(kind, name)
    base = run(kind, name, faults=False) if TRANSPORTS[kind].lockstep else None
    case = CASES[name]
    w = r.worst(*case.window)
    ref = f"fault-free run {base.worst(*case.window):.3f} m" if base is not None else \
        f"real time, {r.counters['late_periods']} late periods"
    print(f"\n{kind}: {case.what}: max position error {w:.3f} m over [{case.window[0]:g}, {case.window[1]:g}) s "
          f"({ref})")
    if not TRANSPORTS[kind].lockstep:
        # the run is valid only if the world kept (roughly) real time
        assert r.counters["late_periods"] <= 0.25 * len(r.t), r.counters["late_periods"]
    return r, base


def test_fault_thruster_stops_answering(kind):
    r, _ = faulted(kind, "thruster_silent")
    c = r.counters
    assert r.worst(*CASES["thruster_silent"].window) < 1.0
    assert c["node_thr0_available"] == 0 and c["node_thr0_reason"] == 2 and c["node_thr0_n_timeouts"] == 1
    assert c["drive_timeouts"] >= 1  # the dead drive's thrust went to zero
    assert any("THR1 unavailable" in t for _, t in r.texts) and any(t == "thruster lost" for _, t in r.texts)
    t = np.asarray(r.t)
    assert np.asarray(r.f_act0_N)[t > T_FAULT_S + 10.0].max() < 10.0  # spun down (first-order lag, T_f = 1 s)


def test_fault_can_frames_dropped(kind):
    r, _ = faulted(kind, "can_drop")
    c = r.counters
    assert r.worst(*CASES["can_drop"].window) < 1.0
    n_frames = c["wire_dropped"] + c["drive_cmd_ok"] + c["drive_fb_sent"]  # rough denominator
    assert c["wire_dropped"] > 0.05 * n_frames
    assert c["drive_cmd_gap"] > 0  # the drives saw the node's counter skip
    assert c["node_mode"] == 1


def test_fault_corrupted_frames(kind):
    r, _ = faulted(kind, "can_corrupt")
    c = r.counters
    assert r.worst(*CASES["can_corrupt"].window) < 1.0
    node_crc = sum(c[f"node_thr{i}_n_fb_crc"] for i in range(4))
    assert c["wire_corrupted"] > 0 and node_crc > 0 and c["drive_cmd_crc"] > 0  # both ends refused and counted
    assert c["node_mode"] == 1


def test_fault_nav_dropout(kind):
    r, _ = faulted(kind, "nav_dropout")
    c = r.counters
    # nav stale after 0.3 s (commands held), nav timeout after 2 s -> STANDBY (thrust ramps down); the operator
    # re-engages when nav is back: the ship drifts for about 3 s of ramp-down and returns
    assert r.worst(*CASES["nav_dropout"].window) < 2.0
    assert c["nav_suppressed"] > 0 and c["node_n_nav_stale_ticks"] > 0
    assert any(t.startswith("nav stale") for _, t in r.texts) and any(t.startswith("nav timeout") for _, t in r.texts)
    assert c["op_reengage"] == 1 and c["node_mode"] == 1
    t, e = r.arrays()
    assert e[t >= T_FAULT_S + 25.0].max() < 0.5  # back on station


def test_fault_mavlink_garbage(kind):
    r, _ = faulted(kind, "mav_garbage")
    c = r.counters
    assert r.worst(*CASES["mav_garbage"].window) < 1.0
    assert c["mav_garbage_bytes"] > 0 and c["node_n_mav_parse_err"] > 0 and c["node_mode"] == 1


def test_fault_parameter_write_out_of_range(kind):
    r, base = faulted(kind, "param_write")
    c = r.counters
    assert c["node_n_param_set_rejected"] == 1
    assert c["node_n_param_set_ok"] == len(run_node_params(None, True))  # only the run's set-up writes
    # the node answered with the unchanged value
    assert r.k1x_echo == pytest.approx(0.055, rel=1e-6)
    if base is not None:  # and, in lockstep, the run is the fault-free run to the bit
        assert r.err_m == base.err_m and base.counters["node_n_param_set_rejected"] == 0
