"""A real ground station against holdfastd on vcan0, in the test VM (issue 12 item 6): MAVProxy 1.8.75 (pinned,
headless, driven through a pty) on holdfastd's MAVLink UDP port; holdfastd drives the SIL's thrusters over vcan0
and gets its nav from the SIL world over UDP (``--transport vcan-daemon``, what ``holdfast-sil run --transport
vcan-daemon --gcs udpout:127.0.0.1:PORT`` builds). The session and the .tlog checks are the host test's
(tests/python/mavproxy_session.py), with every timeout and observation window scaled by HOLDFAST_VM_SLOW (Python,
MAVProxy included, runs 15-40 times slower under TCG). The host's "parameters within 3 s" is measured and printed
here, not asserted (tests/python/test_gcs_mavproxy.py asserts it).

HOLDFAST_VM_GCS=short (``make test-vcan``): detect, parameter download, MANUAL by name, engage (arm, HOLD),
GUIDED by name, disengage (disarm, MANUAL), the .tlog parsed; =full (``make vm-gcs``): the host's whole session.
"""

from __future__ import annotations

import json
import os
import shutil
import threading
import time
from typing import Any

import mavproxy_session as mps
from holdfast_sil import scenario, sim
from holdfast_sil.link import make_link
from holdfast_sil.transport.daemon import BUILD

SLOW = float(os.environ.get("HOLDFAST_VM_SLOW", "10"))
FULL = os.environ.get("HOLDFAST_VM_GCS", "short") == "full"
#: the node's fast telemetry at 1 Hz instead of 10 Hz (docs/node.md, MAVLink output: the setting for a slow radio
#: link): MAVProxy under TCG drains its UDP socket more slowly than 10 Hz telemetry fills it, and the kernel then
#: drops datagrams, a COMMAND_ACK among them (measured: an engage's ACK never printed in 50 s)
TEL_FAST_DIV = 10


class _SessionOver(Exception):
    """Raised in the world's period hook once the ground station's session has ended."""


def _world(scn: scenario.Scenario, link: Any, stop: threading.Event, out: dict[str, Any]) -> None:
    def hook(t: float) -> None:
        out["t"] = t
        if stop.is_set():
            raise _SessionOver
    link.on_period = hook
    try:
        sim.run(scn, link=link)
    except _SessionOver:
        pass
    except BaseException as e:  # noqa: BLE001 - reported by the test
        out["error"] = e


def test_mavproxy_against_holdfastd_on_vcan0(tmp_path):
    assert mps.MAVPROXY.exists(), "MAVProxy is pinned in sil/requirements-nodeps.txt (make deps)"
    port = mps.free_udp_port()
    scn = scenario.build({"name": "vm-gcs", "duration_s": 3600.0, "seed": 1, "physics_hz": 50.0,
                          "initial": {"eta": [0.0, 0.0, 0.0]}, "setpoint": {"eta_d": [0.0, 0.0, 0.0]},
                          "sea": {"case": "none"}, "thrusters": {"apply": "thrusters"}})
    link = make_link("vcan-daemon", scn.ctrl_cfg, len(scn.specs), "double", gcs=f"udpout:127.0.0.1:{port}",
                     node_params={"TEL_FAST_DIV": TEL_FAST_DIV})
    stop = threading.Event()
    world: dict[str, Any] = {}
    th = threading.Thread(target=_world, args=(scn, link, stop, world), daemon=True)
    th.start()
    t0 = time.monotonic()
    con = None
    try:
        con = mps.Console(mps.mavproxy_argv(port, tmp_path, mps.SESSION_MODULES), tmp_path)
        if FULL:
            fig = mps.operator_session(con, slow=SLOW, detect_timeout_s=60.0 * SLOW, verbose=True)
        else:
            fig = mps.operator_session(con, slow=SLOW, detect_timeout_s=60.0 * SLOW, short=True, verbose=True)
    finally:
        if con is not None:
            con.close()
        stop.set()
        th.join(timeout=60.0)
        stats = link.stop()
        late, periods, max_late = link.late, link.k, link.max_late_s
        # the session's record, kept in the work tree (the VM's /tmp is gone after power-off)
        keep = BUILD / "vm" / "gcs-session"
        shutil.rmtree(keep, ignore_errors=True)
        keep.mkdir(parents=True)
        (keep / "holdfastd.log").write_text(link.log())
        if con is not None:
            (keep / "mavproxy-console.txt").write_text(con.text)
        for f in tmp_path.rglob("*.tlog"):
            shutil.copy(f, keep / f.name)
        link.close()
    wall = time.monotonic() - t0
    assert "error" not in world, world.get("error")
    (BUILD / "vm" / "gcs-session" / "figures.json").write_text(json.dumps(fig))
    tl = mps.check_tlog(tmp_path, fig, slow=SLOW, short=not FULL, home=False)  # SESSION_MODULES request none
    print(f"\nMAVProxy vs holdfastd on vcan0 ({'full' if FULL else 'short'} session, slow x{SLOW:g}): detected "
          f"{fig['detect_s']:.1f} s after MAVProxy's start, {fig['n_params']} parameters {fig['params_s']:.2f} s "
          f"after detection (host goal < 3 s), session {fig['session_s']:.1f} s, {wall:.1f} s in all; world "
          f"{periods} periods, {late} late (max {max_late * 1e3:.0f} ms); holdfastd {stats.get('ticks')} ticks, "
          f"{stats.get('overruns')} overruns; .tlog {tl['n_messages']} messages ({tl['n_node']} from the node)")
    sign = stats["signing"]  # holdfastd's --stats: the key MAVProxy set, and the refused unsigned write
    if FULL:
        assert sign["key_set"] == 1 and sign["require"] == 1 and sign["n_auth_refused"] >= 1, sign
    else:
        assert sign["key_set"] == 0 and sign["n_auth_refused"] == 0, sign
    assert late <= 0.25 * periods  # the world kept (roughly) real time
