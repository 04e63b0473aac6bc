"""Thruster drives on the CAN bus: the far end of the node's thruster protocol, written from the DBC alone.

Every frame is encoded and decoded with cantools from ``firmware/node/holdfast.dbc`` (the file the C codec is
generated from), and the CRC-8 below is written from the protocol's definition, not from the C code: each SIL run
over a wire therefore cross-checks the node's generated codec and its CRC against an independent implementation.

Protocol (holdfast.dbc, docs/node.md), per thruster k = 1..8:

    THRk_CMD  0x110 + k - 1  node -> drive  CRC, COUNTER, ENABLE, THRUST_SP (N), AZIMUTH_SP (rad)
    THRk_FB   0x120 + k - 1  drive -> node  CRC, COUNTER, READY, FAULT, LOCAL_CTRL, RUNNING, THRUST, AZIMUTH, RPM
    NODE_STATUS 0x130        node -> all    CRC, COUNTER, MODE, AVAIL_MASK, ALARMS, NAV_AGE, ...

    CRC-8 (SAE J1850): poly 0x1D, init 0xFF, final xor 0xFF, not reflected, over the 11-bit CAN id as 2 bytes
    little-endian, then data[1..7]; the CRC sits in data[0]. COUNTER: +1 mod 16 per frame sent.

What a drive does (``ThrusterDrive``), the behaviour the node's watchdogs are tested against:

* a command frame is accepted only with length 8, a good CRC and a counter different from the last accepted one
  (a repeat is a stale frame); an accepted frame with ENABLE = 1 sets the thrust and azimuth setpoints;
* **command timeout**: when no command has been accepted for ``cmd_timeout_s`` (default 0.5 s, D-TRN-2) or
  ENABLE = 0, the thrust setpoint is zero; the azimuth holds where it is;
* feedback every period: the actual thrust, azimuth and propeller speed of the simulated thruster, READY = 1,
  RUNNING while enabled and turning, FAULT / LOCAL_CTRL as injected;
* faults: ``silent`` (the drive stops answering: no feedback, and its thrust spins down because the drive has
  dropped out), ``fault`` (FAULT bit set, thrust to zero), ``local`` (LOCAL_CTRL set: the drive ignores remote
  commands).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import can
import cantools

from ..angles import wrap_pi
from .faults import FrameImpairment

REPO = Path(__file__).resolve().parents[3]
DBC_PATH = REPO / "firmware" / "node" / "holdfast.dbc"

CMD_ID0 = 0x110
FB_ID0 = 0x120
NODE_STATUS_ID = 0x130
N_DRIVES_MAX = 8


def crc8_j1850(can_id: int, data: bytes | bytearray | Sequence[int]) -> int:
    """CRC-8 SAE J1850 of the thruster protocol: poly 0x1D, init 0xFF, xorout 0xFF, MSB first, over
    (can_id & 0xFF, can_id >> 8 & 0xFF, data[1], ..., data[7]). data must hold 8 bytes (data[0] is the CRC)."""
    if len(data) != 8:
        raise ValueError("the thruster protocol CRC covers 8-byte frames only")
    crc = 0xFF
    for byte in (can_id & 0xFF, (can_id >> 8) & 0xFF, *data[1:8]):
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def load_dbc(path: Path | str = DBC_PATH) -> cantools.database.can.Database:
    """The protocol database (strict: overlapping signals or bad lengths are an error)."""
    db = cantools.database.load_file(str(path), strict=True)
    assert isinstance(db, cantools.database.can.Database)
    return db


def encode_frame(db: cantools.database.can.Database, name: str, signals: dict[str, float]) -> can.Message:
    """Encode message name with the given signals (CRC computed, any CRC in signals ignored)."""
    msg = db.get_message_by_name(name)
    data = bytearray(msg.encode({**signals, "CRC": 0}, scaling=True, strict=True))
    data[0] = crc8_j1850(msg.frame_id, data)
    return can.Message(arbitration_id=msg.frame_id, data=bytes(data), is_extended_id=False, dlc=8)


def decode(db: cantools.database.can.Database, frame: can.Message) -> dict[str, float]:
    """Physical values of every signal of a protocol frame (numbers only: the DBC has no value tables)."""
    sig = db.decode_message(frame.arbitration_id, bytes(frame.data), scaling=True, decode_choices=False)
    assert isinstance(sig, dict)
    return {k: float(v) for k, v in sig.items()}  # type: ignore[arg-type]


def check_frame(frame: can.Message) -> str | None:
    """None if frame is a well-formed protocol frame (11-bit id, 8 bytes, good CRC), else why not."""
    if frame.is_extended_id or frame.is_remote_frame or frame.is_error_frame:
        return "kind"
    if frame.dlc != 8 or len(frame.data) != 8:
        return "len"
    if frame.data[0] != crc8_j1850(frame.arbitration_id, frame.data):
        return "crc"
    return None


@dataclass
class DriveCounters:
    """What one drive saw on the bus."""

    cmd_ok: int = 0        # command frames accepted
    cmd_crc: int = 0       # refused: CRC mismatch
    cmd_len: int = 0       # refused: not 8 bytes / wrong kind
    cmd_stale: int = 0     # refused: alive counter repeated
    cmd_gap: int = 0       # accepted frames whose counter skipped (frames lost on the way)
    cmd_range: int = 0     # refused: azimuth outside [-pi, pi] or non-finite
    timeouts: int = 0      # transitions into command timeout
    fb_sent: int = 0       # feedback frames sent


@dataclass
class ThrusterDrive:
    """One thruster drive (index 0-based; CAN numbering is index + 1)."""

    index: int
    f_max_N: float = 65.0e3
    f_min_N: float = 0.0          # < 0: reversible or tunnel thruster, astern limit -f_min_N (D-ALLOC-10)
    cmd_timeout_s: float = 0.5
    rpm_max: float = 180.0
    f_sp_N: float = 0.0
    alpha_sp_rad: float = 0.0
    enable: bool = False
    t_cmd_s: float | None = None
    last_counter: int | None = None
    fb_counter: int = 0
    silent: bool = False
    fault: bool = False
    local: bool = False
    timed_out: bool = True
    fb_thrust_override: float | None = None  # reported THRUST whatever the thrust is (a bad sensor)
    counters: DriveCounters = field(default_factory=DriveCounters)

    @property
    def cmd_id(self) -> int:
        return CMD_ID0 + self.index

    @property
    def fb_id(self) -> int:
        return FB_ID0 + self.index

    def on_command(self, db: cantools.database.can.Database, frame: can.Message, t_s: float) -> bool:
        """Offer a frame with this drive's command id; True if accepted."""
        why = check_frame(frame)
        c = self.counters
        if why is not None:
            if why == "crc":
                c.cmd_crc += 1
            else:
                c.cmd_len += 1
            return False
        sig = decode(db, frame)
        counter = int(sig["COUNTER"])
        if self.last_counter is not None and counter == self.last_counter:
            c.cmd_stale += 1
            return False
        alpha = float(sig["AZIMUTH_SP"])
        thrust = float(sig["THRUST_SP"])
        if not (math.isfinite(alpha) and math.isfinite(thrust)) or abs(alpha) > math.pi + 1e-3:
            c.cmd_range += 1
            return False
        if self.last_counter is not None and counter != (self.last_counter + 1) % 16:
            c.cmd_gap += 1
        self.last_counter = counter
        c.cmd_ok += 1
        if self.silent or self.local:
            return True  # on the bus, but a dead or locally controlled drive does not act on it
        self.enable = bool(sig["ENABLE"])
        self.f_sp_N = min(max(thrust, min(self.f_min_N, 0.0)), self.f_max_N)
        self.alpha_sp_rad = alpha
        self.t_cmd_s = t_s
        return True

    def setpoint(self, t_s: float, alpha_now_rad: float) -> tuple[float, float]:
        """Thrust and azimuth the drive is steering to at t_s (zero thrust after the command timeout)."""
        stale = self.t_cmd_s is None or t_s - self.t_cmd_s > self.cmd_timeout_s + 1e-9
        if stale and not self.timed_out:
            self.counters.timeouts += 1
        self.timed_out = stale
        if self.silent or self.fault or self.local or stale or not self.enable:
            return 0.0, (alpha_now_rad if stale or self.silent or self.fault else self.alpha_sp_rad)
        return self.f_sp_N, self.alpha_sp_rad

    def feedback(self, db: cantools.database.can.Database, f_N: float, alpha_rad: float) -> can.Message | None:
        """The feedback frame for the actual thrust and azimuth (None when the drive is silent)."""
        if self.silent:
            return None
        f_rep = f_N if self.fb_thrust_override is None else self.fb_thrust_override
        # the signal's own scaling and range (the DBC of the vessel: holdfast_sil.dbc; 5 N, +-163,835 N shipped)
        sig = db.get_message_by_name(f"THR{self.index + 1}_FB").get_signal_by_name("THRUST")
        step = float(sig.scale)
        lo, hi = float(sig.minimum or 0.0), float(sig.maximum or 0.0)  # the DBC declares both (strict load)
        f = min(max(f_rep, lo if self.f_min_N < 0.0 else 0.0), hi)
        a = wrap_pi(alpha_rad)
        a = min(max(a, -3.1416), 3.1416)
        # fixed-pitch propeller: T = K n^2, so n = n_max sqrt(T / T_max)
        rpm = math.copysign(self.rpm_max * math.sqrt(abs(f) / self.f_max_N), f) if self.f_max_N > 0 else 0.0
        frame = encode_frame(db, f"THR{self.index + 1}_FB", {
            "COUNTER": self.fb_counter, "READY": 0 if (self.fault or self.local) else 1,
            "FAULT": int(self.fault), "LOCAL_CTRL": int(self.local),
            "RUNNING": int(self.enable and not self.timed_out and f != 0.0 and not self.fault),
            "THRUST": round(f / step) * step, "AZIMUTH": round(a, 4), "RPM": round(min(rpm, 3276.7), 1)})
        self.fb_counter = (self.fb_counter + 1) % 16
        self.counters.fb_sent += 1
        return frame


class DriveBus:
    """The thruster drives of one ship on one CAN bus: receive commands, send feedback, watch the node status.

    ``bus`` is any python-can bus (virtual, socketcan, udp_multicast). The drives drain it on every
    :meth:`poll`; frames that are not theirs (the node status, other traffic) are decoded and kept as
    ``node_status`` when they are the node status. ``faults`` (optional) acts on frames in both directions.
    """

    def __init__(self, bus: can.BusABC, n_thr: int, *, f_max_N: Sequence[float] | None = None,
                 f_min_N: Sequence[float] | None = None, cmd_timeout_s: float = 0.5,
                 faults: FrameImpairment | None = None,
                 db: cantools.database.can.Database | None = None) -> None:
        if not 1 <= n_thr <= N_DRIVES_MAX:
            raise ValueError(f"n_thr must be in 1..{N_DRIVES_MAX}")
        self.bus = bus
        self.db = db or load_dbc()
        fmax = list(f_max_N) if f_max_N is not None else [65.0e3] * n_thr
        fmin = list(f_min_N) if f_min_N is not None else [0.0] * n_thr
        self.drives = [ThrusterDrive(i, f_max_N=fmax[i], f_min_N=fmin[i], cmd_timeout_s=cmd_timeout_s)
                       for i in range(n_thr)]
        self.faults = faults
        self.node_status: dict[str, float] | None = None  # the latest NODE_STATUS frame, decoded
        self.n_node_status = 0
        self.n_node_status_bad = 0
        self.n_other = 0
        self._by_cmd_id = {d.cmd_id: d for d in self.drives}
        self._fb_ids = {d.fb_id for d in self.drives}

    def poll(self, t_s: float, limit: int = 10_000) -> int:
        """Drain the bus and act on every frame; returns the number of frames read."""
        n = 0
        for _ in range(limit):
            frame = self.bus.recv(timeout=0.0)
            if frame is None:
                break
            n += 1
            self.offer(frame, t_s)
        return n

    def offer(self, frame: can.Message, t_s: float) -> None:
        """Act on one frame as received from the bus."""
        fid = frame.arbitration_id
        if fid in self._fb_ids:
            return  # our own feedback, looped back by the bus
        if self.faults is not None:
            got = self.faults.apply(frame)
            if got is None:
                return
            frame = got
        drive = self._by_cmd_id.get(fid)
        if drive is not None:
            drive.on_command(self.db, frame, t_s)
            if self.faults is not None and self.faults.duplicate:
                drive.on_command(self.db, frame, t_s)
        elif fid == NODE_STATUS_ID:
            if check_frame(frame) is None:
                self.node_status = decode(self.db, frame)
                self.n_node_status += 1
            else:
                self.n_node_status_bad += 1
        else:
            self.n_other += 1

    def setpoints(self, t_s: float, alpha_now: Sequence[float]) -> tuple[list[float], list[float]]:
        """Thrust and azimuth setpoints the drives apply at t_s."""
        f: list[float] = []
        a: list[float] = []
        for d, al in zip(self.drives, alpha_now, strict=True):
            fi, ai = d.setpoint(t_s, al)
            f.append(fi)
            a.append(ai)
        return f, a

    def send_feedback(self, f_N: Sequence[float], alpha_rad: Sequence[float]) -> int:
        """One feedback frame per drive that answers; returns the number put on the bus."""
        n = 0
        for d, fi, ai in zip(self.drives, f_N, alpha_rad, strict=True):
            frame = d.feedback(self.db, fi, ai)
            if frame is None:
                continue
            if self.faults is not None:
                frame = self.faults.apply(frame)
                if frame is None:
                    continue
            self.bus.send(frame)
            n += 1
            if self.faults is not None and self.faults.duplicate:
                self.bus.send(frame)
                n += 1
        return n

    def counters(self) -> dict[str, int]:
        """Sums over the drives, plus the node-status frames seen."""
        out: dict[str, int] = {}
        for d in self.drives:
            for k, v in vars(d.counters).items():
                out[k] = out.get(k, 0) + int(v)
        out["node_status"] = self.n_node_status
        out["node_status_bad"] = self.n_node_status_bad
        return out
