"""The world's side of the wire, common to every transport: the thruster drives on the CAN bus, the nav sensor
and the operator (a ground station) on MAVLink, and the wire faults of the run (:mod:`.faults`). It knows nothing
of where the node runs: :mod:`.lockstep` and :mod:`.daemon` move its frames and bytes to the node and back.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can
import numpy as np
from pymavlink.dialects.v20 import common as mav2  # type: ignore[import-untyped]

from .faults import FrameImpairment, WirePlan
from .gcs import GCS_MODE_HOLD, MODE_AUTO, OPERATOR_SYSID, GroundStation
from .mavlink import ByteLink, NavSensor
from .nmea import NmeaNavSensor
from .thruster_drive import DriveBus, load_dbc

#: MAVLink component ids of the nav references: A (MAV_COMP_ID_GPS) and B (MAV_COMP_ID_GPS2)
NAV_COMPIDS = (220, 221)


#: seed streams of the references' errors (second word of the SeedSequence, after sensors.STREAM_*), + source
STREAM_NAVREF = 9201


@dataclass
class RefBias:
    """An independent, slowly varying error of each nav reference: per source and axis a stationary first-order
    Gauss-Markov process (the law of sensors.gauss_markov, D-SEA-2): north and east with std pos_sigma_m, heading
    with std hdg_sigma_deg, correlation time tau_s, b(t + h) = a b(t) + sigma sqrt(1 - a^2) n, a = exp(-h / tau_s),
    b(0) ~ N(0, sigma^2), advanced with the world's time. One seeded stream per source
    (numpy SeedSequence([plan seed, STREAM_NAVREF + source])): the references' errors are independent."""

    pos_sigma_m: float = 0.3
    hdg_sigma_deg: float = 0.1
    tau_s: float = 300.0

    def __post_init__(self) -> None:
        ok = all(isinstance(v, (int, float)) and math.isfinite(v) for v in (self.pos_sigma_m, self.hdg_sigma_deg,
                                                                            self.tau_s))
        if not ok or self.pos_sigma_m < 0.0 or self.hdg_sigma_deg < 0.0 or self.tau_s <= 0.0:
            raise ValueError(f"reference bias {self!r}: sigmas >= 0 and tau_s > 0 expected")


class _BiasStream:
    """One reference's error (RefBias) as the world's time advances."""

    def __init__(self, cfg: RefBias, seed: int, source: int) -> None:
        self.sigma = np.array([cfg.pos_sigma_m, cfg.pos_sigma_m, math.radians(cfg.hdg_sigma_deg)])
        self.tau_s = cfg.tau_s
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, STREAM_NAVREF + source]))
        self.b = self.sigma * self.rng.standard_normal(3)
        self.t: float | None = None

    def at(self, t: float) -> np.ndarray:
        if self.t is not None and t > self.t:
            a = math.exp(-(t - self.t) / self.tau_s)
            self.b = a * self.b + self.sigma * math.sqrt(1.0 - a * a) * self.rng.standard_normal(3)
        if self.t is None or t > self.t:
            self.t = t
        return self.b


def fresh_samples(ci: Any) -> tuple[bool, bool]:
    """(position, heading): which of the sensors' samples dp_ctrl_in_t.meas_flags marks as delivered this period
    (DP_MEAS_POS, DP_MEAS_HDG; firmware/core/dp_ctrl.h)."""
    flags = int(ci.meas_flags)
    return bool(flags & 1), bool(flags & 2)


def nav_node_params(nav_sources: int) -> dict[str, float]:
    """Node parameters that bind the world's nav references: none for one (the node takes nav from any
    component, its default), NAV_COMPID / NAV2_COMPID for two (docs/node.md, Two nav sources)."""
    if nav_sources == 1:
        return {}
    return {"NAV_COMPID": float(NAV_COMPIDS[0]), "NAV2_COMPID": float(NAV_COMPIDS[1])}


class World:
    """Drives + nav sensor(s) + operator + wire faults; knows nothing of where the node runs.

    nav_sources: 1 (one reference, the default) or 2: two independent GLOBAL_POSITION_INT + ATTITUDE streams from
    components NAV_COMPIDS on the same link (a DP2 configuration). With the SIL's ideal sensors both carry the
    measured state, plus each its own independent error when ref_bias is given (RefBias); the nav faults of the plan
    act on the source they name."""

    def __init__(self, bus: can.BusABC, n_thr: int, f_max_N: Sequence[float], op_link: ByteLink,
                 nav_link: ByteLink, plan: WirePlan | None, datum: tuple[float, float], cmd_timeout_s: float,
                 engage: bool, f_min_N: Sequence[float] | None = None, nav_sources: int = 1,
                 ref_bias: RefBias | None = None, dbc_file: Path | None = None, nav_protocol: str = "mavlink",
                 nmea_links: tuple[ByteLink, ByteLink] | None = None) -> None:
        if nav_sources not in (1, 2):
            raise ValueError(f"nav_sources = {nav_sources!r}: expected 1 or 2")
        if nav_protocol not in ("mavlink", "nmea"):
            raise ValueError(f"nav_protocol = {nav_protocol!r}: expected 'mavlink' or 'nmea'")
        if nav_protocol == "nmea" and (nav_sources != 1 or nmea_links is None):
            raise ValueError("nav_protocol 'nmea': one nav source, and the GNSS and gyro lines (nmea_links)")
        #: NMEA 0183 instead of MAVLink nav: GGA on the GNSS line, HDT on the gyrocompass's (.nmea)
        self.nmea = NmeaNavSensor(datum) if nav_protocol == "nmea" else None
        if nmea_links is not None:
            self.nmea_gnss, self.nmea_gyro = nmea_links
        self.plan = plan or WirePlan()
        self.impairment = FrameImpairment(seed=self.plan.seed)
        # dbc_file: the vessel's DBC (holdfast_sil.dbc: its thrust scaling); None: the shipped one
        self.drives = DriveBus(bus, n_thr, f_max_N=f_max_N, f_min_N=f_min_N, cmd_timeout_s=cmd_timeout_s,
                               faults=self.impairment, db=load_dbc(dbc_file) if dbc_file is not None else None)
        self.nav = NavSensor(datum=datum, compid=NAV_COMPIDS[0])
        self.navs = [self.nav] + [NavSensor(datum=datum, compid=c) for c in NAV_COMPIDS[1:nav_sources]]
        if self.plan.faults and any(f.source >= nav_sources for f in self.plan.faults):
            raise ValueError("a wire fault names nav source B but the world sends one reference")
        self.nav_link = nav_link
        self.op = GroundStation(op_link, sysid=OPERATOR_SYSID, datum=datum)
        self.engage = engage
        #: set once a ground station of its own is connected (bytes from it, or an answer of the node to another
        #: system): the built-in operator then stops acting (no re-engage, no setpoint), the GCS is in charge
        self.gcs_in_charge = False
        self.reengage = True
        self.n_reengage = 0
        self.engaged = False
        self.t_engage_req = -1e9
        self.sp_sent: tuple[float, float, float] | None = None
        self._sp_pending: tuple[float, float, float] | None = None
        self.t_sp_req = -1e9
        self.n_sp_refused = 0
        self.n_nav_suppressed = 0
        self.n_garbage_bytes = 0
        self._param_writes_done: set[int] = set()
        self._has_drive_faults = any(f.kind in ("drive_fault", "fb_thrust") for f in self.plan.faults)
        self._nav_frozen: list[tuple[list[float], list[float]] | None] = [None] * nav_sources
        self._bias = [_BiasStream(ref_bias, self.plan.seed, s) for s in range(nav_sources)] if ref_bias else None
        self._rng = random.Random(self.plan.seed + 7)

    def apply_faults(self, t: float) -> None:
        drop = self.plan.active("can_drop", t)
        corrupt = self.plan.active("can_corrupt", t)
        self.impairment.drop_p = max((f.p for f in drop), default=0.0)
        self.impairment.corrupt_p = max((f.p for f in corrupt), default=0.0)
        silent = {f.thruster for f in self.plan.active("thruster_silent", t)}
        for d in self.drives.drives:
            d.silent = d.index in silent
        if self._has_drive_faults:
            faulted = {f.thruster for f in self.plan.active("drive_fault", t)}
            override = {f.thruster: f.value for f in self.plan.active("fb_thrust", t)}
            for d in self.drives.drives:
                d.fault = d.index in faulted
                d.fb_thrust_override = override.get(d.index)
        self.impairment.duplicate = bool(self.plan.active("can_duplicate", t))
        for f in self.plan.active("mav_garbage", t):
            junk = bytes(self._rng.randrange(256) for _ in range(f.n_bytes))
            self.op.send_raw(junk)
            self.n_garbage_bytes += len(junk)
        for i, f in enumerate(self.plan.faults):
            if f.kind == "param_write" and i not in self._param_writes_done and t + 1e-9 >= f.t_s:
                self.op.set_param(f.name, f.value)
                self._param_writes_done.add(i)

    def send_inputs(self, t: float, t_wire: float, eta: Sequence[float], nu: Sequence[float],
                    f_fb: Sequence[float], alpha_fb: Sequence[float],
                    fresh: tuple[bool, bool] | None = None) -> int:
        """Feedback frames and nav for the state at world time t (stamped with the wire clock t_wire); returns
        the number of feedback frames sent.

        fresh None: both nav messages every period (the paper's sensors: the state of every period). fresh
        (pos, hdg): the sensors' samples as they arrive (sensors.py): GLOBAL_POSITION_INT only in a period a
        GNSS fix was delivered, ATTITUDE only in one a heading was (a 1 Hz receiver sends once a second)."""
        n = self.drives.send_feedback(f_fb, alpha_fb)
        if fresh is not None and not (fresh[0] or fresh[1]):
            return n
        for s in range(len(self.navs)):
            self._send_nav(s, t, t_wire, eta, nu, fresh)
        return n

    def _active(self, kind: str, t: float, source: int) -> list[Any]:
        return [f for f in self.plan.active(kind, t) if f.source == source]

    def _send_nav(self, s: int, t: float, t_wire: float, eta: Sequence[float], nu: Sequence[float],
                  fresh: tuple[bool, bool] | None = None) -> None:
        """GLOBAL_POSITION_INT + ATTITUDE of nav source s (fresh: only the messages whose sample is new), with
        the plan's nav faults on that source."""
        nav = self.navs[s]
        if self._bias is not None:
            b = self._bias[s].at(t)
            eta = [float(eta[0]) + float(b[0]), float(eta[1]) + float(b[1]), float(eta[2]) + float(b[2])]
        if self._active("nav_dropout", t, s):
            self.n_nav_suppressed += 1
            return
        both = bool(self._active("nav_freeze", t, s))
        gnss = bool(self._active("gnss_freeze", t, s))
        if both or gnss:
            frozen = self._nav_frozen[s]
            if frozen is None:
                frozen = self._nav_frozen[s] = ([float(x) for x in eta], [float(x) for x in nu])
            if gnss and not both:
                self._write_nav(nav, t_wire, frozen, (eta, nu), fresh)
                return
            eta, nu = frozen
        else:
            self._nav_frozen[s] = None
        for f in self._active("nav_offset", t, s):
            eta = [float(eta[0]) + f.dx_m, float(eta[1]) + f.dy_m, float(eta[2])]
        pose = (eta, nu)
        self._write_nav(nav, t_wire, pose, pose, fresh)

    def _write_nav(self, nav: NavSensor, t_wire: float, pos: tuple[Sequence[float], Sequence[float]],
                   att: tuple[Sequence[float], Sequence[float]], fresh: tuple[bool, bool] | None) -> None:
        """The position (from the pose pos) and the heading (from att) onto the nav link(s): both, or the fresh
        ones. MAVLink: GLOBAL_POSITION_INT + ATTITUDE on nav_link; NMEA: GGA on the GNSS line, HDT on the gyro's."""
        send = fresh if fresh is not None else (True, True)
        if self.nmea is not None:
            if send[0]:
                self.nmea_gnss.write(self.nmea.gga(t_wire, pos[0]))
            if send[1]:
                self.nmea_gyro.write(self.nmea.hdt(att[0]))
            return
        msgs = nav.messages(t_wire, *pos)
        if att is not pos:  # a frozen GNSS beside a live gyro: the heading from the live pose
            msgs[1] = nav.messages(t_wire, *att)[1]
        nav.n_sent += 1
        self.nav_link.write(b"".join(nav.codec.pack(m) for m, new in zip(msgs, send, strict=True) if new))

    def ready(self, eta_d: Sequence[float]) -> bool:
        """AUTO acknowledged and the setpoint on eta_d acknowledged."""
        if not self.engaged or self.sp_sent is None:
            return False
        return max(abs(float(a) - b) for a, b in zip(eta_d, self.sp_sent, strict=True)) < 1e-6

    def operate(self, t: float, eta_d: Sequence[float]) -> None:
        """The operator: request AUTO once the node reports a thruster available (its CAN status frame), then
        keep the setpoint on eta_d (DO_REPOSITION, re-sent every 0.5 s until acknowledged)."""
        op = self.op
        op.poll()
        if op.n_foreign_acks:
            self.gcs_in_charge = True  # the node answers another ground station's commands
        if not self.engage or self.gcs_in_charge:
            return
        status = self.drives.node_status
        if self.engaged and status is not None and int(status["MODE"]) != MODE_AUTO and self.reengage:
            # the node dropped to STANDBY by itself (nav timeout, no thruster) and said so: the operator
            # re-engages once nav and a thruster are back, as a DP operator acknowledging the alarm would
            # (a policy of the simulation, D-TRN-4)
            if float(status["NAV_AGE"]) < 0.25 and int(status["AVAIL_MASK"]) != 0:
                self.engaged = False
                self.sp_sent = None
                self._sp_pending = None
                op.acks = [a for a in op.acks if a[0] not in (mav2.MAV_CMD_DO_SET_MODE, mav2.MAV_CMD_DO_REPOSITION)]
                self.t_engage_req = -1e9
                self.n_reengage += 1
            else:
                return
        if not self.engaged:
            if op.ack_for(mav2.MAV_CMD_DO_SET_MODE) == mav2.MAV_RESULT_ACCEPTED:
                self.engaged = True
            elif t - self.t_engage_req >= 0.5 - 1e-9:
                if status is not None and int(status["AVAIL_MASK"]) != 0:
                    op.acks = [a for a in op.acks if a[0] != mav2.MAV_CMD_DO_SET_MODE]
                    op.set_mode(GCS_MODE_HOLD)
                    self.t_engage_req = t
            if not self.engaged:
                return
        if self._sp_pending is not None:
            res = op.ack_for(mav2.MAV_CMD_DO_REPOSITION)
            if res == mav2.MAV_RESULT_ACCEPTED:
                self.sp_sent = self._sp_pending
                self._sp_pending = None
            elif res is not None:
                self.n_sp_refused += 1
                self._sp_pending = None
        target = (float(eta_d[0]), float(eta_d[1]), float(eta_d[2]))
        if self.sp_sent is not None and max(abs(a - b) for a, b in zip(target, self.sp_sent, strict=True)) < 1e-6:
            return
        if self._sp_pending is None or t - self.t_sp_req >= 0.5 - 1e-9:
            op.acks = [a for a in op.acks if a[0] != mav2.MAV_CMD_DO_REPOSITION]
            op.reposition(*target)
            self.t_sp_req = t
            self._sp_pending = target

    def commands(self, t: float, alpha_now: Sequence[float], out: Any, n_thr: int) -> None:
        """What the drives steer to, into the dp_ctrl_out_t the run loop reads."""
        f, a = self.drives.setpoints(t, alpha_now)
        for i in range(n_thr):
            out.f_cmd_N[i] = f[i]
            out.alpha_cmd_rad[i] = a[i]

    def counters(self) -> dict[str, int]:
        out = {f"drive_{k}": v for k, v in self.drives.counters().items()}
        out.update(wire_dropped=self.impairment.n_dropped, wire_corrupted=self.impairment.n_corrupted,
                   nav_suppressed=self.n_nav_suppressed, mav_garbage_bytes=self.n_garbage_bytes,
                   op_reengage=self.n_reengage, op_sp_refused=self.n_sp_refused,
                   gcs_bad_bytes=self.op.codec.n_bad, op_statustexts=len(self.op.statustexts))
        return out



def run_node_params(params: dict[str, float] | None, step_setpoint: bool) -> dict[str, float]:
    """Node parameters of a SIL run. step_setpoint: the node's setpoint jumps to a new target, as the
    scenarios' eta_d does in the paper (SP_SPEED = SP_YAWRATE = 0; the node's own default moves it at
    0.5 m/s and 0.02 rad/s; docs/deviations.md D-TRN-3)."""
    out = {"SP_SPEED": 0.0, "SP_YAWRATE": 0.0} if step_setpoint else {}
    out.update(params or {})
    return out

