"""Processor-in-the-loop: the node's board image in QEMU (mps2-an386) over its UARTs, against the in-process float
build of the same node (docs/pil.md). Needs `make pil-image` (make test-pil builds it).

The short slice of `make test`: one thruster lost under PIL (what the node reports, how close the ship stays to
the in-process run), the SLCAN framer's refusals through a real serial line, lockstep determinism, and a clean
stop (disabled zero commands on the bus, exit status 0, no process left behind).
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from holdfast_sil import metrics, sim
from holdfast_sil.scenario import load_scenario
from holdfast_sil.transport.faults import WireFault, WirePlan
from holdfast_sil.transport.gcs import GCS_MODE_GUIDED
from holdfast_sil.transport.lockstep import WireLink
from holdfast_sil.transport.pil import PIL_ELF, PilLink, compare_metrics
from holdfast_sil.transport.thruster_drive import CMD_ID0, decode, load_dbc
from pymavlink.dialects.v20 import common as mav2  # type: ignore[import-untyped]

SCN = "case2-ftc-ado-ads-kchi-half"  # the default scheme (config/holdfast.toml), Case 2 sea


@pytest.fixture(scope="module", autouse=True)
def _image() -> None:
    assert PIL_ELF.exists(), f"{PIL_ELF} missing: run `make pil-image`"


def _pil(scn, **kw) -> PilLink:
    return PilLink(scn.ctrl_cfg, len(scn.specs), "float", **kw)


def test_pil_thruster_lost_matches_in_process_float() -> None:
    """THR1 stops answering at 10 s: the board declares it lost, reallocates, and the ship follows the in-process
    float node's trajectory bit for bit; no period is missed; the stop puts four disabled zero commands on the bus."""
    scn = load_scenario(SCN, {"duration_s": 30.0})
    plan = WirePlan([WireFault("thruster_silent", 10.0, thruster=0)])
    # the board's datum policy (first fix), so that both nodes work in the same local frame
    ref_link = WireLink(scn.ctrl_cfg, len(scn.specs), "float", can_kind="virtual", plan=plan, node_datum=False)
    try:
        ref = sim.run(scn, link=ref_link, variant="float")
        ref_texts = [t for _, t in ref_link.world.op.statustexts]
    finally:
        ref_link.close()
    link = _pil(scn, plan=WirePlan([WireFault("thruster_silent", 10.0, thruster=0)]))
    try:
        res = sim.run(scn, link=link, variant="float")
        texts = [t for _, t in link.world.op.statustexts]
        meas = link.measurements()
        assert link.stop() == 0
        proc = link.proc
    finally:
        link.close()
    assert proc is not None and proc.poll() is not None
    assert any("THR1 unavailable" in t for t in texts), texts
    assert texts == ref_texts
    assert meas["missed"] == 0 and meas["lost"] == 0 and meas["refused"] == 0
    assert np.all(np.isfinite(res.eta))
    # the same node, the same float32 arithmetic (dp_mathf.c instead of two C libraries): bit for bit
    assert np.array_equal(res.eta, ref.eta)
    assert np.array_equal(res.out["tau_c"], ref.out["tau_c"])
    # every metric within the replay conformance's tolerance of the in-process float run
    bad = [c for c in compare_metrics(metrics.from_result(ref), metrics.from_result(res)) if not c["ok"]]
    assert not bad, bad
    status = link.world.drives.node_status
    assert status is not None and int(status["AVAIL_MASK"]) == 0b1110
    db = load_dbc()
    stops = [decode(db, m) for m in link.stop_frames]
    assert sorted(m.arbitration_id for m in link.stop_frames) == [CMD_ID0 + i for i in range(4)]
    assert all(s["THRUST_SP"] == 0 and s["ENABLE"] == 0 for s in stops), stops


def test_pil_runs_the_estimator_at_sea_and_bridges_a_gnss_dropout_bit_for_bit() -> None:
    """The board, built MEASURED, switched to the wave filter by the scenario's EST_* parameters (EST_MODE last),
    at sea with realistic sensors (each sample sent once, as delivered) and a 10 s GNSS dropout: the same bits as
    the in-process float node configured directly, EST_STALE raised and cleared on the board as there, AUTO
    throughout, no period missed."""
    scn = load_scenario("seagoing-hs25-dropout-est", {"duration_s": 30.0, "sensors.gnss.dropouts": [[10.0, 20.0]]})
    ref_link = WireLink(scn.ctrl_cfg, len(scn.specs), "float", can_kind="virtual", node_datum=False)
    try:
        ref = sim.run(scn, link=ref_link, variant="float")
        ref_texts = [t for _, t in ref_link.world.op.statustexts]
    finally:
        ref_link.close()
    link = _pil(scn)
    try:
        assert list(link.params)[-1] == "EST_MODE"
        res = sim.run(scn, link=link, variant="float")
        texts = [t for _, t in link.world.op.statustexts]
        meas = link.measurements()
        status = link.world.drives.node_status
        assert link.stop() == 0
    finally:
        link.close()
    assert meas["missed"] == 0 and meas["lost"] == 0 and meas["refused"] == 0
    assert status is not None and int(status["MODE"]) == 1          # AUTO at the end, through the dropout
    assert np.array_equal(res.eta, ref.eta) and np.array_equal(res.out["f_cmd_N"], ref.out["f_cmd_N"])
    assert texts == ref_texts
    assert "nav estimator stale: predicting" in texts and "cleared: nav estimator stale: predicting" in texts


def test_pil_runs_the_kalman_pid_at_sea_bit_for_bit() -> None:
    """The configuration that meets the heading goal (seagoing-hs25-est-pid-kalman: the DP PID, no observer, no
    ADS, the Kalman-designed yaw gains of the estimator, D-NAV-12) reaches the board as parameters (OBS_KIND,
    LAW_KIND, ADS_ENABLE in STANDBY, EST_EXPL and EST_K11/K12/K2, EST_MODE last) and runs bit for bit."""
    scn = load_scenario("seagoing-hs25-est-pid-kalman", {"duration_s": 30.0})
    ref_link = WireLink(scn.ctrl_cfg, len(scn.specs), "float", can_kind="virtual", node_datum=False)
    try:
        ref = sim.run(scn, link=ref_link, variant="float")
    finally:
        ref_link.close()
    link = _pil(scn)
    try:
        assert {"LAW_KIND", "EST_EXPL", "EST_K11_N", "EST_K2_N"} <= set(link.params)
        res = sim.run(scn, link=link, variant="float")
        meas = link.measurements()
        assert link.stop() == 0
    finally:
        link.close()
    assert meas["missed"] == 0 and meas["lost"] == 0 and meas["refused"] == 0
    assert np.array_equal(res.eta, ref.eta) and np.array_equal(res.out["f_cmd_N"], ref.out["f_cmd_N"])


def test_pil_slcan_refusals_gcs_and_determinism() -> None:
    """Malformed SLCAN lines (extended id, bad hex, wrong length) are refused with BEL and counted by the board
    while the node keeps ticking; a ground station on the board's MAVLink line sees a surface boat in GUIDED (DP
    engaged, on the operator's setpoint) and downloads every parameter; two lockstep runs of the same world are
    bit-identical."""
    scn = load_scenario(SCN, {"duration_s": 3.0})
    runs = []
    for attempt in range(2):
        link = _pil(scn)
        try:
            gcs = link.attach_gcs()
            link.on_period = lambda t, g=gcs: g.request_params() if t == 0.0 else None
            if attempt == 0:
                port = link.bus.serialPortOrig  # python-can's own serial port: the line the frames use
                port.write(b"T123456781AA\r" + b"t1ZZ100\r" + b"t11083D0000\r")
                port.flush()
            r = sim.run(scn, link=link, variant="float")
            runs.append(r)
            gcs.poll()
            assert link.reports[-1].n_refused == (3 if attempt == 0 else 0)
            assert link.reports[-1].missed == 0
            assert gcs.heartbeat is not None and gcs.heartbeat.type == mav2.MAV_TYPE_SURFACE_BOAT
            assert gcs.mode == GCS_MODE_GUIDED  # engaged, on the operator's reposition (docs/gcs.md)
            assert gcs.params_complete() and len(gcs.params) == gcs.param_count > 100
        finally:
            link.close()
    assert np.array_equal(runs[0].eta, runs[1].eta)
    assert np.array_equal(runs[0].out["tau_c"], runs[1].out["tau_c"])


def test_pil_board_timer_ticks_in_real_time() -> None:
    """tick=timer: the board ticks from its CMSDK timer (guest idle time follows the host clock), the world follows
    the board's reports as a ground station would see it in real time; the node engages and holds."""
    scn = load_scenario(SCN, {"duration_s": 2.0})
    link = _pil(scn, tick="timer")
    try:
        t0 = time.monotonic()
        res = sim.run(scn, link=link, variant="float")
        wall = time.monotonic() - t0
        ks = [r.k for r in link.reports]
        assert link.stop() == 0
    finally:
        link.close()
    assert all(b > a for a, b in zip(ks, ks[1:], strict=False))
    # 2 s of world plus the engage periods, on the board's own 10 Hz clock: at least that long on the wall
    assert wall >= 0.9 * (len(ks) - 1) * 0.1
    assert link.world.engaged and np.all(np.isfinite(res.eta))


def test_pil_refuses_a_configuration_it_cannot_take() -> None:
    """The board runs its built-in configuration: a difference no node parameter expresses is refused before
    QEMU starts (no process)."""
    scn = load_scenario(SCN, {"config.model.D": [[1.0e4, 0.0, 0.0], [0.0, 2.0e4, 0.0], [0.0, 0.0, 3.0e7]]})
    t0 = time.monotonic()
    with pytest.raises(Exception, match="model.D"):
        _pil(scn)
    assert time.monotonic() - t0 < 5.0
