"""The ship's sensors as a ship's sensors speak: NMEA 0183 (IEC 61162-1) sentences made by pynmeagps.

:class:`NmeaNavSensor` turns a position sample into a GGA sentence (the GNSS receiver's line: UTC time of fix,
latitude and longitude in degrees and decimal minutes, five decimals, about 2 cm) and a heading sample into an HDT
sentence (the gyrocompass's line, four decimals of a degree). The node reads each line with its own parser
(firmware/node/dp_nmea.c, one ``dp_nmea_t`` per line, ``dp_node_rx_nmea``); the same world sends MAVLink instead
by default (:class:`~.mavlink.NavSensor`).
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Sequence

from pynmeagps import GET, NMEAMessage  # type: ignore[import-untyped]

from .mavlink import DEFAULT_DATUM, local_to_global

#: UTC time of day at world time 0 of a run (any time works; noon keeps a day's runs clear of midnight)
UTC0_S = 12 * 3600.0


def utc_time(t_s: float) -> dt.time:
    """UTC time of day of world time t_s (ms resolution, wraps at midnight)."""
    ms = int(round((UTC0_S + t_s) * 1000.0)) % 86_400_000
    s, ms = divmod(ms, 1000)
    return dt.time(s // 3600, (s // 60) % 60, s % 60, ms * 1000)


class NmeaNavSensor:
    """GGA (GNSS, talker GP) and HDT (gyrocompass, talker HE) for the local pose, projected about the datum as
    :class:`~.mavlink.NavSensor` does (lat/lon to 1e-7 deg first, so both protocols carry the same point)."""

    def __init__(self, datum: tuple[float, float] = DEFAULT_DATUM) -> None:
        self.datum = datum
        self.n_gga = 0
        self.n_hdt = 0

    def gga(self, t_fix_s: float, eta: Sequence[float]) -> bytes:
        """The GGA sentence of a fix taken at world time t_fix_s at eta[0] north, eta[1] east of the datum."""
        lat_e7, lon_e7 = local_to_global(self.datum, float(eta[0]), float(eta[1]))
        lat, lon = lat_e7 * 1e-7, lon_e7 * 1e-7
        msg = NMEAMessage("GP", "GGA", GET, time=utc_time(t_fix_s), lat=lat, NS="N" if lat >= 0 else "S",
                          lon=lon, EW="E" if lon >= 0 else "W", quality=2, numSV=14, HDOP=0.7, alt=0.0,
                          altUnit="M", sep=0.0, sepUnit="M")
        self.n_gga += 1
        return bytes(msg.serialize())

    def hdt(self, eta: Sequence[float]) -> bytes:
        """The HDT sentence of heading eta[2] (rad, any branch): true heading in [0, 360) deg."""
        deg = math.degrees(float(eta[2])) % 360.0
        self.n_hdt += 1
        return bytes(NMEAMessage("HE", "HDT", GET, headingT=round(deg, 4) % 360.0, headingTu="T").serialize())
