"""Interop with a real ground station: MAVProxy (pinned in sil/requirements-nodeps.txt, headless, driven through a
pseudo-terminal as an operator types) against the SIL node (``holdfast-sil run --transport virtual --gcs
udpout:...``, the node in lockstep paced to real time). One session, in the order an operator works (docs/gcs.md):
detect, parameter download (under 3 s), a parameter write, every mode by name, arm/disarm = engage/disengage, a
reposition ("guided") that keeps the heading, signing set up from the GCS, an unsigned write refused while the
unsigned GCS's background requests raise no alarm, and the session's .tlog parsed with pymavlink. The session
itself is tests/python/mavproxy_session.py, shared with the VM run against holdfastd on vcan0
(tests/vm/test_vm_gcs.py).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from mavproxy_session import MAVPROXY, Console, check_tlog, free_udp_port, mavproxy_argv, operator_session

pytestmark = pytest.mark.realtime  # MAVProxy and the node on the wall clock (about 45 s, mostly waiting)

REPO = Path(__file__).resolve().parents[2]
SCENARIO = """
name = "gcs-mavproxy"
duration_s = 150.0
seed = 1
physics_hz = 50.0
[initial]
eta = [0.0, 0.0, 0.0]
[setpoint]
eta_d = [0.0, 0.0, 0.0]
[sea]
case = "none"
[thrusters]
apply = "thrusters"
"""


def test_mavproxy_session_against_the_sil_node(tmp_path):
    assert MAVPROXY.exists(), "MAVProxy is pinned in sil/requirements-nodeps.txt (make deps)"
    port = free_udp_port()
    (tmp_path / "gcs.toml").write_text(SCENARIO)
    sil = subprocess.Popen([sys.executable, "-m", "holdfast_sil", "run", str(tmp_path / "gcs.toml"), "--transport",
                            "virtual", "--gcs", f"udpout:127.0.0.1:{port}", "--out", str(tmp_path / "run"),
                            "--no-progress"], stdout=open(tmp_path / "sil.log", "w"), stderr=subprocess.STDOUT,
                           cwd=REPO, start_new_session=True)
    con = Console(mavproxy_argv(port, tmp_path), tmp_path)
    try:
        fig = operator_session(con)
    finally:
        con.close()
        if sil.poll() is None:
            os.killpg(sil.pid, signal.SIGTERM)
            sil.wait(timeout=10)
    print(f"parameter download: {fig['n_params']} parameters {fig['params_s']:.2f} s after detection")
    assert fig["params_s"] < 3.0
    check_tlog(tmp_path, fig)
