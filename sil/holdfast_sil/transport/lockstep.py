"""The node through cffi, in process and in lockstep with the world (transports ``virtual`` and ``vcan``); the
node as its own process in real time is :mod:`.daemon`. Names and options: :data:`holdfast_sil.link.TRANSPORTS`.

Whatever the transport, one ``exchange`` is one control period of the world at time t:

1. the thruster drives (:class:`~.thruster_drive.DriveBus`) put one feedback frame each on the bus (actual
   thrust and azimuth of the simulated thrusters); the nav sensor sends GLOBAL_POSITION_INT + ATTITUDE;
2. the node reads them, ticks, and puts its command frames and telemetry on the wire;
3. the drives decode the commands (CRC, alive counter, command timeout -> zero thrust) and the thrust and
   azimuth they steer to become ``last_out.f_cmd_N`` / ``alpha_cmd_rad``: what the run loop applies is what came
   over the wire, not what the controller computed.

The harness also plays the operator (a pymavlink ground station): once the node reports itself ready it
requests AUTO, and it repositions the setpoint to the scenario's ``eta_d`` whenever that changes. Further ground
stations attach with :meth:`WireLink.attach_gcs` (in-memory) or ``gcs=`` (any pymavlink connection string, e.g.
``udpout:127.0.0.1:14550`` for MAVProxy or QGroundControl).

Wire faults (:class:`~.faults.WirePlan`) are applied by the world's side of the wire, so they act the same on every
transport: a drive that stops answering, lost and corrupted CAN frames, a nav dropout, garbage bytes and
out-of-range parameter writes on MAVLink.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import can

from .. import dbc as dbcmod
from ..link import ControllerLink, LinkError, load_core
from .can_bus import drain, open_bus
from .faults import WirePlan
from .gcs import GroundStation
from .mavlink import DEFAULT_DATUM, MemoryLink
from .node import NodeCore
from .thruster_drive import CMD_ID0, FB_ID0, NODE_STATUS_ID
from .world import RefBias, World, fresh_samples, nav_node_params, run_node_params

T0_US = 1_000_000  # the node's clock at t = 0 of a lockstep run (any monotonic origin works)


def _copy_out(dst: Any, src: Any, n_thr: int) -> None:
    """Telemetry fields of the node's dp_ctrl_out_t (the commands come from the wire, see World.commands)."""
    for name in ("tau_c", "tau_T", "tau_alloc", "d_hat", "L_hat", "s_do", "s_v", "chi", "e_eta", "e_v",
                 "e_v_tilde"):
        a, b = getattr(dst, name), getattr(src, name)
        a[0], a[1], a[2] = b[0], b[1], b[2]
    for name in ("eta_hat", "nu_hat"):  # what the law ran on: the estimator's output in WAVE_FILTER mode
        a, b = getattr(dst, name), getattr(src, name)
        a[0], a[1], a[2] = b[0], b[1], b[2]
    dst.alloc_iter = src.alloc_iter
    dst.alloc_converged = src.alloc_converged
    dst.flags = src.flags
    dst.nav_flags = src.nav_flags



class WireLink(ControllerLink):
    """The node through cffi, in lockstep with the world, over a python-can bus and in-memory MAVLink.

    can_kind: "virtual" or "socketcan" (vcan0). Deterministic on virtual; on vcan0 each direction waits for
    the frames it knows are coming (a handshake with a timeout, no sleeps), so it is deterministic there too.
    nav_sources: 2 sends two nav references (components 220 and 221) and binds the node to them (NAV_COMPID,
    NAV2_COMPID); 1 (default): one reference, the node's default binding. ref_bias: each reference's own error
    (:class:`~.world.RefBias`; None: the measured state as it is). nav_protocol "nmea": the nav sensors speak
    NMEA 0183 instead of MAVLink, GGA on a GNSS line and HDT on a gyrocompass line (:mod:`.nmea`), each read by a
    parser of its own in the node (``dp_node_rx_nmea``); one reference.
    """

    def __init__(self, ctrl_cfg: dict[str, Any], n_thr: int, variant: str = "double", *, can_kind: str = "virtual",
                 channel: str | None = None, plan: WirePlan | None = None, datum: tuple[float, float] = DEFAULT_DATUM,
                 gcs: str | None = None, cmd_timeout_s: float = 0.5, engage: bool = True,
                 node_params: dict[str, float] | None = None, f_max_N: Sequence[float] | None = None,
                 handshake_timeout_s: float = 5.0, engage_timeout_s: float = 20.0,
                 step_setpoint: bool = True, realtime: bool = False, nav_sources: int = 1,
                 ref_bias: RefBias | None = None, node_datum: bool = True, nav_protocol: str = "mavlink") -> None:
        self.core = load_core(variant)
        params = run_node_params({**nav_node_params(nav_sources), **(node_params or {})}, step_setpoint)
        # node_datum False: the node takes its local frame's datum from the first position fix, as a board
        # without a configured datum does (the PIL image; tools/wcet/pil.py compares with it)
        self.node = NodeCore(ctrl_cfg, T0_US, variant, datum=datum if node_datum else None, params=params)
        if self.node.n_thr != n_thr:
            raise LinkError(f"node configured for {self.node.n_thr} thrusters, the world has {n_thr}")
        self.n_thr = n_thr
        self.dt_s = self.node.dt_s
        chan = channel if channel is not None else (f"holdfast-{id(self)}" if can_kind == "virtual" else None)
        self._handles: list[Any] = []
        try:
            self.node_bus = open_bus(can_kind, chan)
            self._handles.append(self.node_bus)
            self.world_bus = open_bus(can_kind, chan)
            self._handles.append(self.world_bus)
        except Exception:
            self._close_handles()
            raise
        self.can_kind = can_kind
        self.handshake_timeout_s = handshake_timeout_s
        # MAVLink: every endpoint is a MemoryLink pair; the node's bytes go to all of them
        self._mav_ends: list[MemoryLink] = []
        nav_world, nav_node = MemoryLink.pair()
        op_world, op_node = MemoryLink.pair()
        self._mav_ends += [nav_node, op_node]
        self._ext: Any = None
        if gcs:
            from .external import MavutilLink
            ext = MavutilLink(gcs)
            self._handles.append(ext)
            self._mav_ends.append(ext)  # type: ignore[arg-type]
            self._ext = ext
        fmax = list(f_max_N) if f_max_N is not None else [float(t["f_max_N"]) for t in ctrl_cfg["alloc"]["thr"]]
        fmin = [float(t["f_min_N"]) for t in ctrl_cfg["alloc"]["thr"]]  # < 0: reverse thrust (D-ALLOC-10)
        # nav_protocol "nmea": the GNSS receiver and the gyrocompass on NMEA 0183 lines of their own
        self._nmea_ends: list[MemoryLink] = []
        nmea_links = None
        if nav_protocol == "nmea":
            gnss_world, gnss_node = MemoryLink.pair()
            gyro_world, gyro_node = MemoryLink.pair()
            self._nmea_ends = [gnss_node, gyro_node]
            nmea_links = (gnss_world, gyro_world)
            self.node.open_nmea(2)
        self.world = World(self.world_bus, n_thr, fmax, op_world, nav_world, plan, datum, cmd_timeout_s, engage,
                           f_min_N=fmin, nav_sources=nav_sources, ref_bias=ref_bias,
                           dbc_file=dbcmod.dbc_path(dbcmod.thrust_factors(ctrl_cfg)), nav_protocol=nav_protocol,
                           nmea_links=nmea_links)
        self.ffi = self.core.ffi
        self.last_in = self.ffi.new("dp_ctrl_in_t *")
        self.last_out = self.ffi.new("dp_ctrl_out_t *")
        self.k = 0          # world periods
        self.k_node = 0     # node periods (engage runs the node before the world starts)
        self.n_engage_periods = 0
        self.engage_timeout_s = engage_timeout_s
        #: called with the world time at the start of every period (a scripted ground station, a test)
        self.on_period: Callable[[float], None] | None = None
        #: pace exchange() to the wall clock (runs with an external ground station)
        self.realtime = realtime
        #: send nav as the sensors deliver it (set by sim.run for controller.nav = "wave_filter"): each period's
        #: last_in.meas_flags say which samples are new, and only those go on the wire (World.send_inputs)
        self.nav_samples = False
        self._t0_wall: float | None = None
        self._closed = False

    # -------------------------------------------------------------------------------------------------------
    def attach_gcs(self, sysid: int = 254) -> GroundStation:
        """A further ground station on its own in-memory link (it sees all the node's MAVLink)."""
        gcs_world, gcs_node = MemoryLink.pair()
        self._mav_ends.append(gcs_node)
        return GroundStation(gcs_world, sysid=sysid, datum=self.world.nav.datum)

    @property
    def t_s(self) -> float:
        return self.k * self.dt_s

    def _recv_expected(self, bus: can.BusABC, want_ids: set[int], n_expected: int) -> list[can.Message]:
        """Drain bus; on a kernel bus wait (bounded) until n_expected frames with ids in want_ids arrived."""
        got = drain(bus)
        if self.can_kind == "virtual" or n_expected <= 0:
            return got
        n = sum(1 for m in got if m.arbitration_id in want_ids)
        t_end = time.monotonic() + self.handshake_timeout_s
        while n < n_expected:
            m = bus.recv(timeout=max(0.0, t_end - time.monotonic()))
            if m is None:
                raise LinkError(f"CAN handshake: {n} of {n_expected} frames arrived on {self.can_kind} within "
                                f"{self.handshake_timeout_s} s")
            got.append(m)
            if m.arbitration_id in want_ids:
                n += 1
        return got

    def _period(self, t: float, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float],
                f_fb: Sequence[float], alpha_fb: Sequence[float], avail_mask: int) -> int:
        """One node period at world time t (node clock: its own tick count, see engage)."""
        t_us = T0_US + round(self.k_node * self.dt_s * 1e6)
        t_wire = self.k_node * self.dt_s
        w = self.world
        node = self.node
        ci = self.last_in
        for i in range(3):
            ci.eta[i], ci.nu[i], ci.eta_d[i] = eta[i], nu[i], eta_d[i]
        for i in range(self.n_thr):
            ci.f_fb_N[i], ci.alpha_fb_rad[i] = f_fb[i], alpha_fb[i]
        ci.avail_mask = avail_mask  # the world's truth, logged; the node derives its own from feedback
        # 1. world -> wire
        w.apply_faults(t)
        w.operate(t_wire, eta_d)
        n_fb = w.send_inputs(t, t_wire, eta, nu, f_fb, alpha_fb, fresh_samples(ci) if self.nav_samples else None)
        # 2. wire -> node, tick, node -> wire
        fb_ids = set(range(FB_ID0, FB_ID0 + self.n_thr))
        for m in self._recv_expected(self.node_bus, fb_ids, n_fb):
            node.rx_can(m.arbitration_id, bytes(m.data), t_us)
        for line, end in enumerate(self._nmea_ends):
            node.rx_nmea(line, end.read(), t_us)
        for end in self._mav_ends:
            data = end.read()
            if data:
                node.rx_mavlink(data, t_us)
                if end is self._ext:
                    w.gcs_in_charge = True  # an external GCS spoke: the built-in operator hands over
        st = node.tick(t_us)
        frames = node.tx_can()
        for fid, data in frames:
            self.node_bus.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False, dlc=len(data)))
        tel = node.tx_mavlink()
        if tel:
            for end in self._mav_ends:
                end.write(tel)
        # 3. wire -> drives -> commands
        cmd_ids = set(range(CMD_ID0, CMD_ID0 + self.n_thr)) | {NODE_STATUS_ID}
        for m in self._recv_expected(self.world_bus, cmd_ids, len(frames)):
            w.drives.offer(m, t_wire)
        w.commands(t_wire, alpha_fb, self.last_out, self.n_thr)
        _copy_out(self.last_out, node.out, self.n_thr)
        w.op.poll()
        self.k_node += 1
        return st

    def engage(self, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float], f_fb: Sequence[float],
               alpha_fb: Sequence[float], avail_mask: int) -> int:
        """Switch DP on over the wire before the run: the world holds its initial state (a ship waiting for DP)
        while the node's clock runs, the drives answer, the nav flows and the operator requests AUTO and the
        setpoint. Returns 0 once both are acknowledged; LinkError after engage_timeout_s of node time (D-TRN-1)."""
        n_max = int(round(self.engage_timeout_s / self.dt_s))
        for _ in range(n_max):
            self._period(0.0, eta, nu, eta_d, f_fb, alpha_fb, avail_mask)
            if not self.world.engage or self.world.ready(eta_d) or self.world.gcs_in_charge:
                self.n_engage_periods = self.k_node
                return 0
        raise LinkError(f"the node did not engage within {self.engage_timeout_s} s: mode {self.node.mode}, "
                        f"alarms {self.node.alarms:#x}, acks {self.world.op.acks}, texts {self.world.op.statustexts}")

    def exchange(self, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float],
                 f_fb: Sequence[float], alpha_fb: Sequence[float], avail_mask: int) -> int:
        if self.on_period is not None:
            self.on_period(self.k * self.dt_s)
        if self.realtime:  # paced to the wall clock (a ground station watching): absolute deadlines t0 + k dt
            if self._t0_wall is None:
                self._t0_wall = time.monotonic()
            rem = self._t0_wall + self.k * self.dt_s - time.monotonic()
            if rem > 0:
                time.sleep(rem)
        st = self._period(self.k * self.dt_s, eta, nu, eta_d, f_fb, alpha_fb, avail_mask)
        self.k += 1
        return st

    def counters(self) -> dict[str, int]:
        out = {f"node_{k}": v for k, v in self.node.counters().items()}
        out.update(self.world.counters())
        return out

    def _close_handles(self) -> None:
        for h in reversed(self._handles):
            try:
                h.shutdown() if isinstance(h, can.BusABC) else h.close()
            except Exception:  # noqa: BLE001 - closing must go on through every handle
                pass
        self._handles.clear()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._close_handles()
        self.node.close()

