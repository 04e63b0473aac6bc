"""One operator's MAVProxy session against a holdfast node, shared by the host test (tests/python/test_gcs_mavproxy.py:
the SIL node in lockstep) and the VM test (tests/vm/test_vm_gcs.py: holdfastd on vcan0). MAVProxy (pinned in
sil/requirements-nodeps.txt) runs headless and is driven through a pseudo-terminal as an operator types.

:func:`operator_session` is the session, in the order an operator works (docs/gcs.md): detect, parameter download,
a parameter write, every mode by name, arm/disarm = engage/disengage, a reposition ("guided") that keeps the
heading, signing set up from the GCS, an unsigned write refused while the unsigned GCS's background requests raise
no alarm. :func:`check_tlog` parses the session's .tlog with pymavlink and checks it. ``slow`` scales every
timeout and every observation window (1 on the host; Python under TCG runs 15-40 times slower).
"""

from __future__ import annotations

import math
import os
import pty
import re
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from holdfast_sil.transport.mavlink import DEFAULT_DATUM, local_to_global
from pymavlink import mavutil

MAVPROXY = Path(sys.executable).with_name("mavproxy.py")
#: where the session repositions to: 8 m north, 3 m west of the datum
REPOSITION_NE_M = (8.0, -3.0)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


#: the MAVProxy modules the session uses (``--default-modules``; MAVProxy 1.8.75 loads 21 by default, each of
#: which sees every message: under TCG the default set cannot keep up with the node's telemetry)
SESSION_MODULES = "signing,param,arm,mode,cmdlong"


def mavproxy_argv(port: int, state_dir: Path, modules: str | None = None) -> list[str]:
    """MAVProxy listening for the node on 127.0.0.1:port (the node sends there: --gcs / --mav-peer); modules:
    its module list (None: MAVProxy's default)."""
    return [str(MAVPROXY), "--master", f"udpin:127.0.0.1:{port}", "--state-basedir", str(state_dir),
            "--aircraft", "boat", *([f"--default-modules={modules}"] if modules else [])]


class Console:
    """MAVProxy's console through a pty: send a line, wait for a regular expression in what it prints."""

    def __init__(self, argv: list[str], cwd: Path) -> None:
        self.fd, slave = pty.openpty()
        self.proc = subprocess.Popen(argv, stdin=slave, stdout=slave, stderr=slave, cwd=cwd, close_fds=True,
                                     start_new_session=True)
        os.close(slave)
        self.text = ""
        self.pos = 0  # expect() searches from here: what came before was matched already

    def _read(self, timeout_s: float) -> None:
        r, _, _ = select.select([self.fd], [], [], timeout_s)
        if r:
            try:
                self.text += os.read(self.fd, 65536).decode(errors="replace")
            except OSError:
                time.sleep(timeout_s)

    def expect(self, pattern: str, timeout_s: float) -> re.Match[str]:
        rx = re.compile(pattern)
        t_end = time.monotonic() + timeout_s
        while True:
            m = rx.search(self.text, self.pos)
            if m:
                self.pos = m.end()
                return m
            if time.monotonic() > t_end:
                raise AssertionError(f"MAVProxy did not print /{pattern}/ within {timeout_s} s; it printed:\n"
                                     + self.text[self.pos:][-3000:])
            self._read(0.05)

    def settle(self, s: float) -> str:
        """Read for s seconds; returns what was printed (and moves past it)."""
        t_end = time.monotonic() + s
        while time.monotonic() < t_end:
            self._read(0.05)
        out = self.text[self.pos:]
        self.pos = len(self.text)
        return out

    def send(self, line: str) -> None:
        os.write(self.fd, (line + "\n").encode())

    def close(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        os.close(self.fd)


def tlog_messages(path: Path) -> list:
    log = mavutil.mavlink_connection(str(path))
    out = []
    while True:
        m = log.recv_match()
        if m is None:
            return out
        out.append(m)


def operator_session(con: Console, slow: float = 1.0, detect_timeout_s: float = 30.0,
                     short: bool = False, verbose: bool = False) -> dict[str, Any]:
    """The whole session (module docstring); raises AssertionError at the first step that fails. Returns the
    figures: the time from MAVProxy's start to detection, the parameter download after detection, the number of
    parameters, the reposition's target and wall-clock time (for :func:`check_tlog`). short: after the download
    only MANUAL by name, engage (arm, HOLD), GUIDED by name and disengage (disarm, MANUAL). verbose: print each
    step as it starts, with the time since MAVProxy's start (the VM's figures)."""
    t = slow  # every timeout and window below is the host's figure times this
    fig: dict[str, Any] = {}
    t_start = time.monotonic()
    send = con.send

    def say(line: str) -> None:
        if verbose:
            print(f"[{time.monotonic() - t_start:7.1f} s] mavproxy> {line}", flush=True)
        send(line)

    con.send = say  # type: ignore[method-assign]
    expect = con.expect

    def expect_said(pattern: str, timeout_s: float) -> re.Match[str]:
        t_e = time.monotonic()
        m = expect(pattern, timeout_s)
        if verbose:
            print(f"[{time.monotonic() - t_start:7.1f} s]   /{pattern}/ after {time.monotonic() - t_e:.1f} s",
                  flush=True)
        return m

    con.expect = expect_said  # type: ignore[method-assign]
    # detect, then the parameter download (MAVLink FTP refused at once, PARAM_REQUEST_LIST)
    con.expect(r"Detected vehicle 1:1", detect_timeout_s)
    t_detect = time.monotonic()
    fig["detect_s"] = t_detect - t_start
    m = con.expect(r"Received (\d+) parameters", 10.0 * t)
    fig["params_s"] = time.monotonic() - t_detect
    fig["n_params"] = int(m.group(1))
    if short:  # take charge (the built-in operator may have engaged), MANUAL, then engage from it
        con.send("arm throttle")
        con.expect(r"COMPONENT_ARM_DISARM: ACCEPTED", 5.0 * t)
        con.send("mode MANUAL")
        con.expect(r"DO_SET_MODE: ACCEPTED", 5.0 * t)
        con.expect(r"Mode MANUAL", 5.0 * t)
        con.send("arm throttle")
        con.expect(r"COMPONENT_ARM_DISARM: ACCEPTED", 5.0 * t)
        con.expect(r"Mode HOLD", 5.0 * t)
        con.send("mode GUIDED")
        con.expect(r"DO_SET_MODE: ACCEPTED", 5.0 * t)
        con.expect(r"Mode GUIDED", 5.0 * t)
        con.send("disarm")
        con.expect(r"COMPONENT_ARM_DISARM: ACCEPTED", 5.0 * t)
        con.expect(r"Mode MANUAL", 5.0 * t)
        fig["session_s"] = time.monotonic() - t_start
        return fig
    # the GCS is in charge (the built-in operator engaged at start, or not if MAVProxy spoke first): engage,
    # then MANUAL must stay MANUAL (no re-engage behind the GCS's back)
    con.send("arm throttle")
    con.expect(r"COMPONENT_ARM_DISARM: ACCEPTED", 5.0 * t)
    con.settle(1.5 * t)
    con.send("mode MANUAL")
    con.expect(r"DO_SET_MODE: ACCEPTED", 5.0 * t)
    con.expect(r"Mode MANUAL", 5.0 * t)
    after = con.settle(2.0 * t)
    assert "Mode HOLD" not in after and "ARMED" not in after.replace("DISARMED", ""), after
    # a parameter write, read back
    con.send("param set SP_SPEED 0.4")
    con.settle(1.0 * t)
    con.send("param fetch SP_SPEED")
    con.expect(r"SP_SPEED = 0\.4000", 5.0 * t)
    # every mode by name; arm = engage (HOLD), disarm = STANDBY (MANUAL)
    con.send("mode HOLD")
    con.expect(r"Mode HOLD", 5.0 * t)
    con.send("mode GUIDED")
    con.expect(r"Mode GUIDED", 5.0 * t)
    con.send("mode MANUAL")
    con.expect(r"Mode MANUAL", 5.0 * t)
    i_arm = len(con.text)
    con.send("arm throttle")
    con.expect(r"COMPONENT_ARM_DISARM: ACCEPTED", 5.0 * t)
    con.expect(r"Mode HOLD", 5.0 * t)
    con.settle(1.0 * t)
    assert "Arming checks disabled" not in con.text[i_arm:]  # ARMING_CHECK = 1 is in the parameters
    con.send("disarm")
    con.expect(r"COMPONENT_ARM_DISARM: ACCEPTED", 5.0 * t)
    con.expect(r"Mode MANUAL", 5.0 * t)
    con.send("mode ACRO")  # a Rover mode with no DP meaning
    con.expect(r"DO_SET_MODE: DENIED", 5.0 * t)
    # reposition: MAVProxy's "guided LAT LON ALT" (DO_REPOSITION, yaw field 0): moves, heading kept
    con.send("arm throttle")
    con.expect(r"Mode HOLD", 5.0 * t)
    lat, lon = local_to_global(DEFAULT_DATUM, *REPOSITION_NE_M)
    fig["target"] = (lat, lon)
    con.send(f"guided {lat / 1e7:.7f} {lon / 1e7:.7f} 0")
    con.expect(r"DO_REPOSITION: ACCEPTED", 5.0 * t)
    con.expect(r"Mode GUIDED", 5.0 * t)
    fig["t_repos"] = time.time()
    con.settle(3.0 * t)
    # signing from the GCS: SIGN_SETUP allows the first key, MAVProxy's "signing setup" sends SETUP_SIGNING
    con.send("param set SIGN_SETUP 1")
    con.settle(1.0 * t)
    con.send("param fetch SIGN_SETUP")
    con.expect(r"SIGN_SETUP = 1\b", 5.0 * t)
    con.send("signing setup holdfast-gcs-test")
    con.expect(r"signing key set", 5.0 * t)
    con.send("param fetch SIGN_REQUIRE")
    con.expect(r"SIGN_REQUIRE = 1\b", 5.0 * t)
    con.send("param set SP_SPEED 0.3")  # signed: accepted
    con.settle(1.0 * t)
    con.send("param fetch SP_SPEED")
    con.expect(r"SP_SPEED = 0\.3000", 5.0 * t)
    # unsigned GCS: its periodic background requests are answered, no alarm; its write is refused
    con.send("signing disable")
    quiet = con.settle(4.0 * t)
    assert "unsigned write refused" not in quiet, quiet
    con.send("param set SP_SPEED 0.2")
    con.expect(r"AP: unsigned write refused", 5.0 * t)
    con.settle(4.0 * t)  # MAVProxy retries a set 3 times, 1 s apart: let them all be refused
    con.send("signing key holdfast-gcs-test")
    con.settle(0.5 * t)
    con.send("param fetch SP_SPEED")
    con.expect(r"SP_SPEED = 0\.3000", 5.0 * t)   # the refused write changed nothing
    con.send("disarm")
    con.expect(r"COMPONENT_ARM_DISARM: ACCEPTED", 5.0 * t)
    con.settle(1.0 * t)
    fig["session_s"] = time.monotonic() - t_start
    return fig


def check_tlog(state_dir: Path, fig: dict[str, Any], slow: float = 1.0, short: bool = False,
               home: bool = True) -> dict[str, Any]:
    """The session's telemetry log (under MAVProxy's state directory), parsed with pymavlink and checked; returns
    its message counts by type. short: the short session's log (no reposition, no signing). home: HOME_POSITION
    expected (MAVProxy's default modules request it; :data:`SESSION_MODULES` do not)."""
    tlogs = sorted(state_dir.rglob("*.tlog"))
    assert tlogs, "MAVProxy wrote no .tlog"
    msgs = tlog_messages(tlogs[0])
    node = [m for m in msgs if m.get_srcSystem() == 1 and m.get_srcComponent() == 1]
    types = {m.get_type() for m in node}
    need = {"HEARTBEAT", "SYS_STATUS", "GLOBAL_POSITION_INT", "PARAM_VALUE", "COMMAND_ACK", "STATUSTEXT"}
    assert need <= types, types
    assert "BAD_DATA" not in {m.get_type() for m in msgs}
    hb = [m for m in node if m.get_type() == "HEARTBEAT"]
    assert all(m.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA and
               m.type == mavutil.mavlink.MAV_TYPE_SURFACE_BOAT for m in hb)
    assert {m.custom_mode for m in hb} >= {0, 4, 15}
    # SYS_STATUS raises no fence alarm: the geofence bit is healthy whenever it is reported
    assert all(m.onboard_control_sensors_health & mavutil.mavlink.MAV_SYS_STATUS_GEOFENCE
               for m in node if m.get_type() == "SYS_STATUS")
    counts: dict[str, int] = {}
    for m in msgs:
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    out = {"n_messages": len(msgs), "n_node": len(node), "counts": counts}
    if short:
        return out
    assert "POSITION_TARGET_GLOBAL_INT" in types and ("HOME_POSITION" in types or not home), types
    # the reposition: the setpoint heads for the clicked point, the heading it holds is the one before
    lat, lon = fig["target"]
    t_repos = fig["t_repos"]
    tgt = [m for m in node if m.get_type() == "POSITION_TARGET_GLOBAL_INT"]
    before = [m for m in tgt if m._timestamp < t_repos - 0.5]
    after = [m for m in tgt if t_repos + 2.0 < m._timestamp < t_repos + 3.0 * slow]
    assert before and after
    assert abs(math.remainder(after[-1].yaw - before[-1].yaw, 2 * math.pi)) < 1e-3
    d_before = math.hypot(before[-1].lat_int - lat, before[-1].lon_int - lon)
    d_after = math.hypot(after[-1].lat_int - lat, after[-1].lon_int - lon)
    assert d_after < d_before
    # every unsigned write refused was counted and answered: the refused PARAM_SET got the old value back
    texts = [m.text for m in node if m.get_type() == "STATUSTEXT"]
    assert texts.count("unsigned write refused") == 1, texts  # one alarm for the three refused attempts
    return out
