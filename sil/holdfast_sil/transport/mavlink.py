"""MAVLink between the harness, the node and a ground station: byte links, the pymavlink codec, the nav sensor.

Byte links carry raw MAVLink bytes and know nothing of messages:

* :class:`MemoryLink` -- an in-process byte pipe (``MemoryLink.pair()``), for lockstep runs: what one end
  writes the other reads on its next ``read()``, nothing is lost, nothing depends on time;
* :class:`UdpLink` -- one UDP socket: bound to a local port, sending to fixed peers and to every address it
  has heard from (the usual MAVLink-over-UDP convention of autopilots and ground stations).

:class:`MavCodec` encodes and parses MAVLink 2 with pymavlink's generated Python codec (common dialect), an
implementation independent of the node's mavgen C headers. :class:`NavSensor` is the ship's position reference:
it turns the simulated pose into the GLOBAL_POSITION_INT + ATTITUDE pair the node consumes, via a local
flat-earth projection about a datum (:func:`local_to_global`).
"""

from __future__ import annotations

import math
import select
import socket
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Iterable, Sequence
from typing import Any

from pymavlink.dialects.v20 import common as mav2  # type: ignore[import-untyped]

# WGS-84
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)

#: default datum of SIL runs (any point at sea works; the node takes the first fix as its datum unless told)
DEFAULT_DATUM = (31.0, 122.5)


class ByteLink(ABC):
    """A bidirectional byte stream (datagram boundaries are not preserved)."""

    @abstractmethod
    def write(self, data: bytes) -> None: ...

    @abstractmethod
    def read(self) -> bytes:
        """Everything received since the last read (b"" if nothing); never blocks."""

    def wait(self, timeout_s: float) -> bool:
        """Block up to timeout_s for data to read; True if some may be there."""
        return True

    def close(self) -> None:
        return None


class MemoryLink(ByteLink):
    """One end of an in-memory byte pipe. Create both ends with :meth:`pair`."""

    def __init__(self, rx: deque[bytes], tx: deque[bytes]) -> None:
        self._rx = rx
        self._tx = tx
        self.n_tx_bytes = 0

    @classmethod
    def pair(cls) -> tuple[MemoryLink, MemoryLink]:
        a_to_b: deque[bytes] = deque()
        b_to_a: deque[bytes] = deque()
        return cls(b_to_a, a_to_b), cls(a_to_b, b_to_a)

    def write(self, data: bytes) -> None:
        if data:
            self._tx.append(bytes(data))
            self.n_tx_bytes += len(data)

    def read(self) -> bytes:
        if not self._rx:
            return b""
        out = b"".join(self._rx)
        self._rx.clear()
        return out


class UdpLink(ByteLink):
    """MAVLink over UDP: bound to ``bind`` (host, port); sends every write to each of ``peers`` and to each
    address a datagram came from (at most ``max_peers`` learnt). Port 0 binds an ephemeral port (``port``)."""

    def __init__(self, bind: tuple[str, int] = ("127.0.0.1", 0), peers: Iterable[tuple[str, int]] = (),
                 max_peers: int = 4) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self.sock.bind(bind)
            self.sock.setblocking(False)
        except OSError:
            self.sock.close()
            raise
        self.peers: list[tuple[str, int]] = list(peers)
        self.max_peers = max_peers + len(self.peers)
        self.n_rx_bytes = 0
        self.n_tx_bytes = 0

    @property
    def port(self) -> int:
        return int(self.sock.getsockname()[1])

    def write(self, data: bytes) -> None:
        if not data:
            return
        for p in self.peers:
            try:
                self.sock.sendto(data, p)
                self.n_tx_bytes += len(data)
            except OSError:
                pass  # nobody listening yet (ICMP unreachable): UDP semantics, the next period tries again

    def read(self) -> bytes:
        chunks: list[bytes] = []
        while True:
            try:
                data, addr = self.sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:
                continue
            chunks.append(data)
            self.n_rx_bytes += len(data)
            if addr not in self.peers and len(self.peers) < self.max_peers:
                self.peers.append(addr)
        return b"".join(chunks)

    def wait(self, timeout_s: float) -> bool:
        r, _, _ = select.select([self.sock], [], [], max(timeout_s, 0.0))
        return bool(r)

    def close(self) -> None:
        self.sock.close()


class MavCodec:
    """pymavlink MAVLink 2 encoder and robust parser for one local identity (srcSystem, srcComponent)."""

    def __init__(self, sysid: int, compid: int) -> None:
        self.mav = mav2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.n_bad = 0
        self.n_msgs = 0

    def pack(self, msg: Any) -> bytes:
        return bytes(msg.pack(self.mav))

    def parse(self, data: bytes) -> list[Any]:
        """Complete messages in data (partial packets are kept for the next call); bad bytes are counted."""
        if not data:
            return []
        out = []
        for m in self.mav.parse_buffer(data) or []:
            if m.get_type() == "BAD_DATA":
                self.n_bad += 1
                continue
            out.append(m)
        self.n_msgs += len(out)
        return out


# --------------------------------------------------------------------------------------------------------------
# Local flat-earth projection about a datum
# --------------------------------------------------------------------------------------------------------------

def metres_per_degree(lat_deg: float) -> tuple[float, float]:
    """(north, east) metres per degree at latitude lat_deg on the WGS-84 ellipsoid:
    north = pi/180 * a (1 - e^2) / (1 - e^2 sin^2 lat)^(3/2)   (meridional radius of curvature)
    east  = pi/180 * a cos lat / (1 - e^2 sin^2 lat)^(1/2)     (prime-vertical radius times cos lat)"""
    s = math.sin(math.radians(lat_deg))
    w = 1.0 - WGS84_E2 * s * s
    north = math.pi / 180.0 * WGS84_A * (1.0 - WGS84_E2) / (w * math.sqrt(w))
    east = math.pi / 180.0 * WGS84_A * math.cos(math.radians(lat_deg)) / math.sqrt(w)
    return north, east


def datum_e7(datum: tuple[float, float]) -> tuple[int, int]:
    """The datum in deg * 1e7, as the node stores it."""
    return round(datum[0] * 1e7), round(datum[1] * 1e7)


def local_to_global(datum: tuple[float, float], x_m: float, y_m: float) -> tuple[int, int]:
    """(lat, lon) in deg * 1e7 of the point x_m north, y_m east of the datum (lat, lon in degrees). Differences
    are formed in integer 1e-7 deg about the datum rounded to 1e-7 deg, as the node does."""
    lat0, lon0 = datum_e7(datum)
    mn, me = metres_per_degree(lat0 * 1e-7)
    return lat0 + round(x_m / (mn * 1e-7)), lon0 + round(y_m / (me * 1e-7))


def global_to_local(datum: tuple[float, float], lat_e7: int, lon_e7: int) -> tuple[float, float]:
    """Inverse of :func:`local_to_global`: (x north, y east) in metres."""
    lat0, lon0 = datum_e7(datum)
    mn, me = metres_per_degree(lat0 * 1e-7)
    return (lat_e7 - lat0) * mn * 1e-7, (lon_e7 - lon0) * me * 1e-7


class NavSensor:
    """The ship's position reference and gyro compass on MAVLink: GLOBAL_POSITION_INT + ATTITUDE per period.

    encode(t_s, eta, nu) -> bytes of both messages. NED velocity from the body velocity:
        [v_n, v_e] = R(psi) [u, v],  R(psi) = [[cos psi, -sin psi], [sin psi, cos psi]]   (eq. 1, J(psi))
    Quantisation: position 1e-7 deg (about 1.1 cm), velocity 1 cm/s, heading float32 rad.
    """

    def __init__(self, sysid: int = 1, compid: int = 220, datum: tuple[float, float] = DEFAULT_DATUM) -> None:
        self.codec = MavCodec(sysid, compid)  # MAV_COMP_ID_GPS = 220
        self.datum = datum
        self.n_sent = 0

    def messages(self, t_s: float, eta: Sequence[float], nu: Sequence[float]) -> list[Any]:
        x, y, psi = float(eta[0]), float(eta[1]), float(eta[2])
        u, v, r = float(nu[0]), float(nu[1]), float(nu[2])
        lat, lon = local_to_global(self.datum, x, y)
        c, s = math.cos(psi), math.sin(psi)
        vn = u * c - v * s
        ve = u * s + v * c
        psi_w = psi - 2.0 * math.pi * math.floor((psi + math.pi) / (2.0 * math.pi))
        hdg_cdeg = round(math.degrees(psi_w) * 100.0) % 36000
        t_ms = int(t_s * 1000.0) & 0xFFFFFFFF

        def cm_s(val: float) -> int:
            return max(-32768, min(32767, round(val * 100.0)))

        gpi = mav2.MAVLink_global_position_int_message(t_ms, lat, lon, 0, 0, cm_s(vn), cm_s(ve), 0, hdg_cdeg)
        att = mav2.MAVLink_attitude_message(t_ms, 0.0, 0.0, psi_w, 0.0, 0.0, r)
        return [gpi, att]

    def encode(self, t_s: float, eta: Sequence[float], nu: Sequence[float]) -> bytes:
        self.n_sent += 1
        return b"".join(self.codec.pack(m) for m in self.messages(t_s, eta, nu))
