"""Cross-process CAN without the kernel: the node in its own process on python-can's udp_multicast bus.

The whole run (tests/python/netns_station.py: the SIL world in one process, the node host in another, a
pymavlink ground station on UDP) happens inside a private network namespace created for it, whose only
interface is the loopback: the multicast traffic cannot leave the machine (and the bus refuses to open
anywhere else, see test_transport_can.py). Real time: about 25 s. It needs `unshare --net` (root, or user
namespaces for --map-root-user): where that is refused, the test fails with unshare's message.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from holdfast_sil.transport.can_bus import netns_command

pytestmark = pytest.mark.realtime  # two processes on the wall clock (about 25 s, mostly waiting)

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]


def test_node_process_over_udp_multicast_holds_station_and_obeys_the_gcs():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO / "sil") + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run(netns_command([sys.executable, str(HERE / "netns_station.py"), "20"]), env=env,
                          capture_output=True, text=True, timeout=180, cwd=REPO)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("NETNS-RESULT ")]
    assert proc.returncode == 0 and lines, f"rc {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    r = json.loads(lines[-1].split(" ", 1)[1])
    print(f"\nudp_multicast, node in its own process: {r}")
    assert r["heartbeat_type"] == 11                     # MAV_TYPE_SURFACE_BOAT
    assert r["params"] == r["param_count"] > 0           # the whole table arrived
    assert r["reposition_ack"] == 0                      # MAV_RESULT_ACCEPTED
    assert r["start_err_m"] == pytest.approx(0.5, abs=0.01)
    assert r["end_err_max_m"] < 0.35                     # moved 0.5 m and held there in sea state 1
    assert r["node_nav_ok"] > 300                        # nav crossed the process boundary every period
    assert r["late_periods"] <= 0.25 * r["periods"]      # the world kept (roughly) real time: the run is valid
    assert r["stop_frames"] == 4 and r["last_enable"] == [False] * 4  # zero-thrust on SIGTERM reached the drives
