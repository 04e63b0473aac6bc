"""The C node (firmware/node) with the core's navigation estimator (WAVE_FILTER) on the SIL's GNSS dropout scenario:
the samples the seagoing-hs25-dropout-est world delivers (sensors.py, seeded; first-order wave motion included) and
its thrusters' actual feedback go into the node as MAVLink (pymavlink) and CAN (cantools) bytes, one control period
per tick; the node flags each sample once, raises EST_STALE at the estimator's stale_pos_s, stays in AUTO through
the 10 s gap without holding, and clears the alarm after the re-acquisition (docs/node.md "The navigation estimator
in the node"). The node's commands are not fed back (a replay of the in-process run's sensors and thrusters).
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

import cantools
import numpy as np
import pytest
from holdfast_sil import sim
from holdfast_sil.config import fill_cffi
from holdfast_sil.scenario import load_scenario
from holdfast_sil.transport.thruster_drive import crc8_j1850
from pymavlink.dialects.v20 import common as mavlink2

REPO = Path(__file__).resolve().parents[2]
DBC = REPO / "firmware" / "node" / "holdfast.dbc"
DT_US = 100_000
LAT0, LON0 = 595_000_000, 105_000_000
MEAS_POS, MEAS_HDG = 1 << 0, 1 << 1          # dp_ctrl.h meas_flags
ALARM_NAV_STALE, ALARM_NAV_TIMEOUT = 1 << 0, 1 << 1
ALARM_CTRL_REJECT, ALARM_EST_STALE = 1 << 5, 1 << 14   # dp_node.h
MODE_AUTO = 1



def test_node_alarms_and_bridges_the_scenarios_gnss_dropout() -> None:
    try:
        mod: Any = importlib.import_module("holdfast_sil._hf_node_d")
    except ImportError as exc:  # pragma: no cover - the build makes it
        pytest.fail(f"node cffi module not built (make pybind): {exc}")
    if sim.wave_filter_unavailable() is not None:
        pytest.fail(sim.wave_filter_unavailable() or "")
    r = sim.run(load_scenario("seagoing-hs25-dropout-est", {"duration_s": 140.0,
                                                            "sensors.gnss.dropouts": [[100.0, 110.0]]}))
    inp = r.info["inputs"]
    flags = np.asarray(inp["meas_flags"], dtype=np.uint32)
    eta = np.asarray(inp["eta"], dtype=float)
    db: Any = cantools.database.load_file(str(DBC))
    ffi, lib = mod.ffi, mod.lib
    cfg = ffi.new("dp_node_cfg_t *")
    lib.dp_node_default_cfg(cfg)
    fill_cffi(cfg.ctrl, r.scenario.ctrl_cfg)       # the scenario's controller: WAVE_FILTER, its sea's wave model
    assert cfg.ctrl.nav.mode == 1
    cfg.mon.thr_enable = 0   # replay: the drives do what the in-process run did, not what this node commands
    cfg.datum_set, cfg.datum_lat_e7, cfg.datum_lon_e7 = 1, LAT0, LON0
    node = ffi.new("dp_node_t *")
    t0 = 1000
    assert lib.dp_node_init(node, cfg, t0) == 0
    gw = mavlink2.MAVLink(None, srcSystem=42, srcComponent=220)
    rx = mavlink2.MAVLink(None, srcSystem=254, srcComponent=1)
    rx.robust_parsing = True
    buf = ffi.new("uint8_t[]", 8192)
    frames = ffi.new("dp_can_frame_t[]", 64)
    fb_msgs = [db.get_message_by_name(f"THR{i + 1}_FB") for i in range(4)]
    texts: list[tuple[float, str]] = []
    n = len(r.t)
    alarms = np.zeros(n, dtype=np.uint32)
    mode = np.zeros(n, dtype=int)
    fed_pos = 0
    k_engage = 20                                    # 2 s: the first fixes are in
    for k in range(n):
        t_us = t0 + (k + 1) * DT_US
        if flags[k] & MEAS_POS:
            lat = LAT0 + int(round(eta[k, 0] / node.m_per_e7_lat))
            lon = LON0 + int(round(eta[k, 1] / node.m_per_e7_lon))
            data = gw.global_position_int_encode(t_us // 1000, lat, lon, 0, 0, 0, 0, 0, 0).pack(gw)
            assert lib.dp_node_rx_mavlink(node, data, len(data), t_us) == 0
            fed_pos += 1
        if flags[k] & MEAS_HDG:
            yaw = float(np.angle(np.exp(1j * eta[k, 2])))
            data = gw.attitude_encode(t_us // 1000, 0, 0, yaw, 0, 0, 0).pack(gw)
            assert lib.dp_node_rx_mavlink(node, data, len(data), t_us) == 0
        for i, msg in enumerate(fb_msgs):
            d = bytearray(msg.encode({"CRC": 0, "COUNTER": k % 16, "READY": 1, "FAULT": 0, "LOCAL_CTRL": 0,
                                      "RUNNING": 1, "THRUST": float(r.f_act[k, i]),
                                      "AZIMUTH": float(np.angle(np.exp(1j * r.alpha_act[k, i])))}
                                     | {"RPM": 0.0}))
            d[0] = crc8_j1850(msg.frame_id, bytes(d))
            assert lib.dp_node_rx_can(node, msg.frame_id, bytes(d), 8, t_us) == 0
        if k == k_engage:
            assert lib.dp_node_set_mode(node, MODE_AUTO, t_us) == 0
            stale0 = int(node.n_nav_stale_ticks)
            acc0 = int(node.ctrl.nav.n_accepted[0])
            fed0 = fed_pos
        lib.dp_node_tick(node, t_us)
        while lib.dp_node_tx_can(node, frames, 64) > 0:
            pass
        while (m := lib.dp_node_tx_mavlink(node, buf, 8192)) > 0:
            for p in rx.parse_buffer(bytes(ffi.buffer(buf, m))) or []:
                if p.get_type() == "STATUSTEXT":
                    texts.append((float(r.t[k]), p.text))
        alarms[k] = node.alarms
        mode[k] = node.mode
        if k > k_engage:
            assert node.ctrl_status == 0, (r.t[k], node.ctrl_status)
            assert np.all(np.isfinite([node.out.eta_hat[j] for j in range(3)]))
    after = r.t > r.t[k_engage]
    # AUTO throughout, never a held tick, no nav stale / timeout, no refused step: the estimator bridged the gap
    assert np.all(mode[after] == MODE_AUTO)
    assert int(node.n_nav_stale_ticks) == stale0
    assert not np.any(alarms[after] & (ALARM_NAV_STALE | ALARM_NAV_TIMEOUT | ALARM_CTRL_REJECT))
    # every fix handed over once (flagged once per arrival): all used but the reacq_n - 1 held back while the
    # estimator re-acquires after the gap; the gate rejects none in this sea
    reacq = int(r.scenario.ctrl_cfg["nav"]["reacq_n"])
    assert int(node.ctrl.nav.n_accepted[0]) - acc0 == fed_pos - fed0 - (reacq - 1)
    assert int(node.ctrl.nav.n_rejected[0]) == 0
    # EST_STALE: raised stale_pos_s after the last fix before the gap arrived (the node stamps on arrival), held
    # over the gap, cleared after reacq_n (3) fixes at 1 Hz; not raised before the gap
    est = (alarms & ALARM_EST_STALE) != 0
    t_fix = r.t[(flags & MEAS_POS) != 0]
    last_fix = t_fix[t_fix < 100.25].max() + DT_US / 1e6          # the tick that handed it over
    stale_s = r.scenario.ctrl_cfg["nav"]["stale_pos_s"]
    first = r.t[est & (r.t > 90.0)].min()
    assert last_fix + stale_s - 1e-6 <= first <= last_fix + stale_s + 0.2 + 1e-6, (first, last_fix)
    assert not est[after & (r.t < 100.0)].any()
    assert est[(r.t > first) & (r.t < 110.0)].all()
    assert not est[r.t > 113.5].any()
    raised = [t for t, s in texts if s == "nav estimator stale: predicting"]
    cleared = [t for t, s in texts if s == "cleared: nav estimator stale: predicting"]
    assert raised and abs(raised[0] - first) <= 0.11, texts
    assert cleared and 110.0 < cleared[-1] < 113.6, texts
