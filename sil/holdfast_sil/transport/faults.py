"""Faults on the wire: what a run schedules (:class:`WirePlan` of :class:`WireFault`) and the CAN channel's frame
loss and corruption at one moment (:class:`FrameImpairment`, applied by the drives in both directions).

The world's side of the wire (:mod:`.world`) applies them, so they act the same on every transport.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field

import can

WIRE_FAULT_KINDS = ("thruster_silent", "can_drop", "can_corrupt", "nav_dropout", "mav_garbage", "param_write",
                    "nav_freeze", "gnss_freeze", "nav_offset", "can_duplicate", "drive_fault", "fb_thrust")


@dataclass
class WireFault:
    """One fault on the wire from t_s to until_s (None: to the end).

    thruster_silent: drive ``thruster`` (0-based) stops answering (no feedback; its thrust spins down);
    can_drop / can_corrupt: each CAN frame (both directions) lost / one bit flipped with probability ``p``;
    nav_dropout: no nav messages; mav_garbage: ``n_bytes`` random bytes per period on the operator's link;
    param_write: at t_s, the operator writes ``value`` to parameter ``name`` (e.g. out of range);
    nav_freeze: the nav gateway repeats the fix it had at t_s (GLOBAL_POSITION_INT and ATTITUDE, fresh timestamps);
    gnss_freeze: the same for GLOBAL_POSITION_INT only (the gyro's ATTITUDE stays live);
    nav_offset: the position reads ``dx_m`` north, ``dy_m`` east of the truth (velocity and heading unchanged);
    can_duplicate: every CAN frame is delivered twice, both directions (a bridge loop);
    drive_fault: drive ``thruster`` reports FAULT (its thrust goes to zero);
    fb_thrust: drive ``thruster`` reports THRUST = ``value`` N whatever it does (a bad sensor, DBC-valid).

    The nav faults (nav_dropout, nav_freeze, gnss_freeze, nav_offset) act on nav source ``source`` (0: A, the
    only one by default; 1: B, when the world sends two references, ``World(nav_sources=2)``).
    """

    kind: str
    t_s: float
    until_s: float | None = None
    thruster: int = 0
    p: float = 0.0
    n_bytes: int = 64
    name: str = ""
    value: float = 0.0
    dx_m: float = 0.0
    dy_m: float = 0.0
    source: int = 0

    def __post_init__(self) -> None:
        if self.kind not in WIRE_FAULT_KINDS:
            raise ValueError(f"wire fault {self.kind!r}: expected one of {', '.join(WIRE_FAULT_KINDS)}")
        if self.until_s is not None and self.until_s < self.t_s:
            raise ValueError("wire fault ends before it starts")
        if isinstance(self.source, bool) or self.source not in (0, 1):
            raise ValueError(f"wire fault {self.kind!r}: source {self.source!r}: expected 0 (A) or 1 (B)")

    def active(self, t: float) -> bool:
        return t + 1e-9 >= self.t_s and (self.until_s is None or t < self.until_s - 1e-9)


@dataclass
class WirePlan:
    """The wire faults of one run, and the seed of their random draws (frame loss, bit flips, garbage bytes)."""

    faults: list[WireFault] = field(default_factory=list)
    seed: int = 1

    def active(self, kind: str, t: float) -> list[WireFault]:
        return [f for f in self.faults if f.kind == kind and f.active(t)]



@dataclass
class FrameImpairment:
    """The CAN channel between the bus and the drives as it is at one moment, both directions, seeded: what the
    ``can_drop`` / ``can_corrupt`` faults of a :class:`WirePlan` set while they are active.

    drop_p: probability a frame is lost; corrupt_p: probability one random bit of a frame's data is flipped (the
    CRC then fails); duplicate: each frame arrives twice (the ``can_duplicate`` fault). ``active`` switches the
    impairment on and off during a run.
    """

    drop_p: float = 0.0
    corrupt_p: float = 0.0
    seed: int = 1
    active: bool = True
    duplicate: bool = False  # every frame delivered twice (a bridge loop)
    n_dropped: int = 0
    n_corrupted: int = 0
    n_passed: int = 0

    def __post_init__(self) -> None:
        if not (0.0 <= self.drop_p <= 1.0 and 0.0 <= self.corrupt_p <= 1.0):
            raise ValueError("fault probabilities must be in [0, 1]")
        self._rng = random.Random(self.seed)

    def apply(self, frame: can.Message) -> can.Message | None:
        """The frame as it arrives (None if lost)."""
        if not self.active:
            self.n_passed += 1
            return frame
        if self.drop_p > 0.0 and self._rng.random() < self.drop_p:
            self.n_dropped += 1
            return None
        if self.corrupt_p > 0.0 and len(frame.data) > 0 and self._rng.random() < self.corrupt_p:
            data = bytearray(frame.data)
            bit = self._rng.randrange(8 * len(data))
            data[bit // 8] ^= 1 << (bit % 8)
            self.n_corrupted += 1
            return can.Message(arbitration_id=frame.arbitration_id, data=bytes(data), dlc=frame.dlc,
                               is_extended_id=frame.is_extended_id, timestamp=frame.timestamp)
        self.n_passed += 1
        return frame
