"""A byte link to an external MAVLink peer through pymavlink's connection strings (``udpout:HOST:PORT``,
``udpin:HOST:PORT``, ``tcp:HOST:PORT``, ``tcpin:...``): a ground station such as MAVProxy or QGroundControl
attached to a SIL run with ``holdfast-sil run --gcs CONNECTION``."""

from __future__ import annotations

from typing import Any

from pymavlink import mavutil  # type: ignore[import-untyped]

from .mavlink import ByteLink


class MavutilLink(ByteLink):
    """Raw bytes through a pymavlink connection (its own parser is not used: the node's bytes pass through)."""

    def __init__(self, conn: str) -> None:
        self.conn: Any = mavutil.mavlink_connection(conn, source_system=253, autoreconnect=True)
        self.n_rx_bytes = 0
        self.n_tx_bytes = 0

    def write(self, data: bytes) -> None:
        if data:
            try:
                self.conn.write(data)
                self.n_tx_bytes += len(data)
            except OSError:
                pass  # no peer yet (udpin before the GCS spoke, refused udpout): try again next period

    def read(self) -> bytes:
        chunks = []
        for _ in range(64):
            try:
                data = self.conn.recv(65536)
            except OSError:
                break
            if not data:
                break
            chunks.append(bytes(data))
        out = b"".join(chunks)
        self.n_rx_bytes += len(out)
        return out

    def close(self) -> None:
        self.conn.close()
