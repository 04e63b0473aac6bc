"""The node as its own process, in real time: holdfastd on SocketCAN (``vcan-daemon``) or the Python port
(:mod:`.nodehost`) on python-can's udp_multicast (``udp-multicast``), MAVLink on UDP. The world's side is the same
:class:`~.world.World` as in lockstep (:mod:`.lockstep`); the module docstring there describes one period.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import can

from .. import dbc as dbcmod
from ..link import ControllerLink, LinkError, load_core
from .can_bus import open_bus
from .faults import WirePlan
from .gcs import GroundStation
from .mavlink import DEFAULT_DATUM, UdpLink
from .params import ordered, params_for
from .world import World, fresh_samples, run_node_params

REPO = Path(__file__).resolve().parents[3]
BUILD = Path(os.environ.get("HOLDFAST_BUILD", REPO / "build"))
HOLDFASTD = BUILD / "linux" / "holdfastd"
#: the vessel file holdfastd was built from (mk/linux.mk copies it beside the binary; docs/vessels.md)
HOLDFASTD_CONFIG = HOLDFASTD.parent / "holdfastd.toml"


class DaemonLink(ControllerLink):
    """The node in another process (holdfastd, or the Python port for udp_multicast), in real time.

    Each exchange sends the world's state at t, then waits until the period's absolute deadline
    (t0 + (k + 1) dt on the monotonic clock) while draining the bus and the UDP socket; the commands the drives
    hold at the deadline are the period's commands. A world slower than real time is counted (``late``), never
    hidden.
    """

    def __init__(self, ctrl_cfg: dict[str, Any], n_thr: int, variant: str = "double", *,
                 program: str = "holdfastd", can_kind: str = "socketcan", channel: str | None = None,
                 plan: WirePlan | None = None, datum: tuple[float, float] = DEFAULT_DATUM, gcs: str | None = None,
                 cmd_timeout_s: float = 0.5, engage: bool = True, node_params: dict[str, float] | None = None,
                 f_max_N: Sequence[float] | None = None, start_timeout_s: float = 60.0,
                 engage_timeout_s: float = 30.0, extra_args: Sequence[str] = (), check_config: bool = True,
                 step_setpoint: bool = True, nav_protocol: str = "mavlink") -> None:
        self.core = load_core(variant)
        self.n_thr = n_thr
        self.dt_s = float(ctrl_cfg["dt_s"])
        # D-TRN-5: the node process runs its built-in configuration (the vessel file it was built from,
        # config/holdfast.toml unless built with VESSEL=...); what this run changes goes in as node parameters, as
        # an operator's changes would, and a difference no parameter sets is refused (check_config=False: not
        # compared, the built-in configuration runs)
        built = {}
        if check_config:
            from .. import config as cfgmod
            built = params_for(ctrl_cfg, HOLDFASTD_CONFIG if HOLDFASTD_CONFIG.exists() else cfgmod.DEFAULT_CONFIG,
                               "the node process")
        #: the run's node parameters, in the order given to the process (the caller's win over the derived)
        self.params = ordered({**built, **run_node_params(node_params, step_setpoint)})
        #: send nav as the sensors deliver it (set by sim.run for controller.nav = "wave_filter", WireLink)
        self.nav_samples = False
        self.ffi = self.core.ffi
        self.last_in = self.ffi.new("dp_ctrl_in_t *")
        self.last_out = self.ffi.new("dp_ctrl_out_t *")
        self._closed = False
        self._handles: list[Any] = []
        self.proc: subprocess.Popen[bytes] | None = None
        self.lifetime_s = 0.0  # spawn to exit of the node process (set by stop)
        self._t_spawn = 0.0
        self.tmp = tempfile.TemporaryDirectory(prefix="holdfast-daemon-")
        self.stats_path = Path(self.tmp.name) / "stats.json"
        self.log_path = Path(self.tmp.name) / "daemon.log"
        self.stats: dict[str, Any] = {}
        try:
            self.bus = open_bus(can_kind, channel)
            self._handles.append(self.bus)
            self.mav = UdpLink(("127.0.0.1", 0))
            self._handles.append(self.mav)
            # the daemon's port: bind an ephemeral one first, then hand it over (closed just before the start)
            probe = UdpLink(("127.0.0.1", 0))
            self.node_port = probe.port
            probe.close()
            self.mav.peers.append(("127.0.0.1", self.node_port))
            args = ["--mav-bind", f"127.0.0.1:{self.node_port}", "--datum", f"{datum[0]:.7f},{datum[1]:.7f}",
                    "--stats", str(self.stats_path)]
            for name, value in self.params.items():
                args += ["--param", f"{name}={value:.9g}"]
            if gcs:
                host, port = _gcs_peer(gcs)
                args += ["--mav-peer", f"{host}:{port}"]
            nmea_links = None
            if nav_protocol == "nmea":
                # the GNSS and the gyrocompass as NMEA 0183 datagrams to holdfastd's --nmea-udp port (one parser
                # there reads both, as on a ship's IEC 61162-450 network); MAVLink stays the operator's link
                if program != "holdfastd":
                    raise LinkError("nav_protocol 'nmea' needs holdfastd (its --nmea-udp input)")
                probe = UdpLink(("127.0.0.1", 0))
                nmea_port = probe.port
                probe.close()
                nmea = UdpLink(("127.0.0.1", 0), peers=[("127.0.0.1", nmea_port)], max_peers=0)
                self._handles.append(nmea)
                nmea_links = (nmea, nmea)
                args += ["--nmea-udp", f"127.0.0.1:{nmea_port}"]
            elif nav_protocol != "mavlink":
                raise LinkError(f"nav_protocol {nav_protocol!r}: expected 'mavlink' or 'nmea'")
            if program == "holdfastd":
                if not HOLDFASTD.exists():
                    raise LinkError(f"{HOLDFASTD} is not built (make holdfastd)")
                argv = [str(HOLDFASTD), "--can", channel or "vcan0", *args]
            else:
                argv = [sys.executable, "-m", "holdfast_sil.transport.nodehost", "--can-kind", can_kind,
                        "--variant", variant, *(["--channel", channel] if channel else []), *args]
            argv += list(extra_args)
            env = dict(os.environ)
            env["PYTHONPATH"] = str(REPO / "sil") + os.pathsep + env.get("PYTHONPATH", "")
            self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in close()
            self._t_spawn = time.monotonic()
            self.proc = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT, env=env)
            fmax = list(f_max_N) if f_max_N is not None else [float(t["f_max_N"]) for t in ctrl_cfg["alloc"]["thr"]]
            fmin = [float(t["f_min_N"]) for t in ctrl_cfg["alloc"]["thr"]]  # < 0: reverse thrust (D-ALLOC-10)
            self.world = World(self.bus, n_thr, fmax, self.mav, self.mav, plan, datum, cmd_timeout_s, engage,
                               f_min_N=fmin, dbc_file=dbcmod.dbc_path(dbcmod.thrust_factors(ctrl_cfg)),
                               nav_protocol=nav_protocol, nmea_links=nmea_links)
            self._wait_started(start_timeout_s)
        except Exception:
            self.close()
            raise
        self.k = 0          # world periods
        self.k_wire = 0     # real-time periods (engage included)
        self.n_engage_periods = 0
        self.engage_timeout_s = engage_timeout_s
        self.on_period: Callable[[float], None] | None = None
        self.t0: float | None = None
        self.late = 0
        self.max_late_s = 0.0

    def attach_gcs(self, sysid: int = 254) -> GroundStation:
        """A ground station on its own UDP socket talking to the daemon (it announces itself with a heartbeat)."""
        link = UdpLink(("127.0.0.1", 0), peers=[("127.0.0.1", self.node_port)])
        self._handles.append(link)
        gcs = GroundStation(link, sysid=sysid, datum=self.world.nav.datum)
        gcs.send_heartbeat()
        return gcs

    def _wait_started(self, timeout_s: float) -> None:
        """Handshake: the daemon is up once its node status frame is on the bus and its HEARTBEAT on UDP."""
        t_end = time.monotonic() + timeout_s
        w = self.world
        while w.drives.n_node_status == 0 or w.op.n_heartbeats == 0:
            if self.proc is not None and self.proc.poll() is not None:
                raise LinkError(f"the node process exited ({self.proc.returncode}) at start-up:\n{self.log()}")
            if time.monotonic() > t_end:
                raise LinkError(f"the node process did not start within {timeout_s} s:\n{self.log()}")
            w.drives.poll(0.0)
            if w.op.n_heartbeats == 0:
                w.op.send_heartbeat()  # makes the daemon learn our address, then it talks to us
            self.mav.wait(0.05)
            w.op.poll()

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    @property
    def t_s(self) -> float:
        return self.k * self.dt_s

    def _period(self, t: float, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float],
                f_fb: Sequence[float], alpha_fb: Sequence[float], avail_mask: int) -> None:
        """One period at world time t; returns at the period's absolute deadline t0 + (k_wire + 1) dt."""
        now = time.monotonic()
        if self.t0 is None:
            self.t0 = now
        t_wire = self.k_wire * self.dt_s
        w = self.world
        ci = self.last_in
        for i in range(3):
            ci.eta[i], ci.nu[i], ci.eta_d[i] = eta[i], nu[i], eta_d[i]
        for i in range(self.n_thr):
            ci.f_fb_N[i], ci.alpha_fb_rad[i] = f_fb[i], alpha_fb[i]
        ci.avail_mask = avail_mask
        lateness = now - (self.t0 + t_wire)
        if lateness > 0.5 * self.dt_s:
            self.late += 1
        self.max_late_s = max(self.max_late_s, lateness)
        w.apply_faults(t)
        w.operate(t_wire, eta_d)
        w.send_inputs(t, t_wire, eta, nu, f_fb, alpha_fb, fresh_samples(ci) if self.nav_samples else None)
        deadline = self.t0 + t_wire + self.dt_s
        fds: list[Any] = [self.mav.sock]
        try:
            fd = self.bus.fileno()
            if isinstance(fd, int) and fd >= 0:
                fds.append(fd)
        except NotImplementedError:
            pass
        while True:
            w.drives.poll(t_wire)
            w.op.poll()
            rem = deadline - time.monotonic()
            if rem <= 0:
                break
            select.select(fds, [], [], min(rem, 0.02))
        w.commands(t_wire, alpha_fb, self.last_out, self.n_thr)
        self.k_wire += 1
        if self.proc is not None and self.proc.poll() is not None:
            raise LinkError(f"the node process died ({self.proc.returncode}):\n{self.log()}")

    def engage(self, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float], f_fb: Sequence[float],
               alpha_fb: Sequence[float], avail_mask: int) -> int:
        """As WireLink.engage, in real time: periods with the initial state until AUTO and the setpoint are
        acknowledged (LinkError after engage_timeout_s)."""
        n_max = int(round(self.engage_timeout_s / self.dt_s))
        for _ in range(n_max):
            self._period(0.0, eta, nu, eta_d, f_fb, alpha_fb, avail_mask)
            if not self.world.engage or self.world.ready(eta_d) or self.world.gcs_in_charge:
                self.n_engage_periods = self.k_wire
                return 0
        raise LinkError(f"the node did not engage within {self.engage_timeout_s} s: acks {self.world.op.acks}, "
                        f"texts {self.world.op.statustexts}, status {self.world.drives.node_status}\n{self.log()}")

    def exchange(self, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float],
                 f_fb: Sequence[float], alpha_fb: Sequence[float], avail_mask: int) -> int:
        if self.on_period is not None:
            self.on_period(self.k * self.dt_s)
        self._period(self.k * self.dt_s, eta, nu, eta_d, f_fb, alpha_fb, avail_mask)
        self.k += 1
        return 0

    def stop(self, sig: int = signal.SIGTERM, timeout_s: float = 30.0) -> dict[str, Any]:
        """Signal the node process (SIGTERM or SIGINT), wait for it, read its stats; drain the bus (its last
        frames: the zero-thrust commands)."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            self.lifetime_s = time.monotonic() - self._t_spawn
        if self.proc is not None and hasattr(self, "world"):
            t_end = time.monotonic() + 2.0
            # the zero-thrust frames were written before the process exited: they are on the bus now
            while time.monotonic() < t_end and self.world.drives.poll(self.t_s) > 0:
                pass
        if self.stats_path.exists():
            try:
                self.stats = json.loads(self.stats_path.read_text())
            except json.JSONDecodeError:
                self.stats = {}
        return self.stats

    def counters(self) -> dict[str, int]:
        out: dict[str, int] = {"late_periods": self.late}
        if hasattr(self, "world"):
            out.update(self.world.counters())
        for k, v in self.stats.get("node", {}).items():
            out[f"node_{k}"] = int(v)
        for k in ("ticks", "overruns", "missed", "stop_frames"):
            if k in self.stats:
                out[f"daemon_{k}"] = int(self.stats[k])
        return out

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self.stop()
        finally:
            for h in reversed(self._handles):
                try:
                    h.shutdown() if isinstance(h, can.BusABC) else h.close()
                except Exception:  # noqa: BLE001
                    pass
            if getattr(self, "_log", None) is not None:
                self._log.close()
            self.tmp.cleanup()



def _gcs_peer(conn: str) -> tuple[str, int]:
    """(host, port) the daemon should send to for a pymavlink connection string the GCS listens on."""
    body = conn.split(":", 1)[1] if conn.split(":", 1)[0] in ("udp", "udpin", "udpout") else conn
    host, _, port = body.rpartition(":")
    if not host or not port.isdigit():
        raise LinkError(f"--gcs {conn!r}: expected udpout:HOST:PORT (where the ground station listens)")
    return ("127.0.0.1" if host in ("0.0.0.0", "localhost") else host), int(port)

