"""MAVLink side of the transports: byte links, the nav sensor's encoding, the datum projection.

References: pymavlink's own parser (decoding what the nav sensor sent), published WGS-84 lengths of a degree,
and the C node's geodesy (dp_node_geo_to_local through cffi) fed by the nav sensor's encoding.
"""

from __future__ import annotations

import math
import random

import pytest
from holdfast_sil.transport.mavlink import (
    DEFAULT_DATUM,
    MavCodec,
    MemoryLink,
    NavSensor,
    UdpLink,
    global_to_local,
    local_to_global,
    metres_per_degree,
)
from pymavlink.dialects.v20 import common as mav2


def test_memory_link_is_a_lossless_pipe():
    a, b = MemoryLink.pair()
    a.write(b"abc")
    a.write(b"")
    a.write(b"def")
    assert b.read() == b"abcdef" and b.read() == b""
    b.write(b"x")
    assert a.read() == b"x"


def test_udp_link_learns_its_peer_and_answers():
    srv = UdpLink(("127.0.0.1", 0))
    cli = UdpLink(("127.0.0.1", 0), peers=[("127.0.0.1", srv.port)])
    try:
        cli.write(b"hello")
        assert srv.wait(2.0)
        assert srv.read() == b"hello"
        assert srv.peers == [("127.0.0.1", cli.port)]
        srv.write(b"back")
        assert cli.wait(2.0) and cli.read() == b"back"
    finally:
        srv.close()
        cli.close()


def test_metres_per_degree_wgs84_reference_values():
    # published WGS-84 lengths of one degree (e.g. the NGA / Wikipedia "length of a degree" table)
    n0, e0 = metres_per_degree(0.0)
    assert n0 == pytest.approx(110574.3, abs=0.5) and e0 == pytest.approx(111319.5, abs=0.5)
    n45, e45 = metres_per_degree(45.0)
    assert n45 == pytest.approx(111132.1, abs=0.5) and e45 == pytest.approx(78847.0, abs=0.5)


def test_local_global_roundtrip_within_quantisation():
    rng = random.Random(2)
    for _ in range(200):
        x, y = rng.uniform(-5e3, 5e3), rng.uniform(-5e3, 5e3)
        lat, lon = local_to_global(DEFAULT_DATUM, x, y)
        xb, yb = global_to_local(DEFAULT_DATUM, lat, lon)
        assert abs(xb - x) < 0.006 and abs(yb - y) < 0.006  # half of 1e-7 deg (1.1 cm north, 0.95 cm east)


def test_nav_sensor_messages_decode_with_pymavlink():
    nav = NavSensor(datum=DEFAULT_DATUM)
    eta = (12.5, -7.25, math.radians(200.0))    # psi beyond pi: sent wrapped
    nu = (0.8, -0.3, 0.01)
    data = nav.encode(3.2, eta, nu)
    rx = MavCodec(255, 190)
    msgs = {m.get_type(): m for m in rx.parse(data)}
    gpi, att = msgs["GLOBAL_POSITION_INT"], msgs["ATTITUDE"]
    assert gpi.get_srcComponent() == mav2.MAV_COMP_ID_GPS and gpi.time_boot_ms == 3200
    x, y = global_to_local(DEFAULT_DATUM, gpi.lat, gpi.lon)
    assert x == pytest.approx(12.5, abs=0.006) and y == pytest.approx(-7.25, abs=0.006)
    psi = eta[2]
    vn = nu[0] * math.cos(psi) - nu[1] * math.sin(psi)
    ve = nu[0] * math.sin(psi) + nu[1] * math.cos(psi)
    assert gpi.vx == round(vn * 100) and gpi.vy == round(ve * 100)
    assert gpi.hdg == 20000
    assert att.yaw == pytest.approx(math.radians(200.0) - 2 * math.pi, abs=1e-6)
    assert att.yawspeed == pytest.approx(0.01, rel=1e-6)


def test_codec_skips_and_counts_garbage():
    tx = MavCodec(1, 1)
    hb = tx.pack(mav2.MAVLink_heartbeat_message(mav2.MAV_TYPE_SURFACE_BOAT, mav2.MAV_AUTOPILOT_GENERIC, 0, 0, 0, 3))
    rx = MavCodec(255, 190)
    junk = bytes(random.Random(4).randrange(256) for _ in range(300)).replace(b"\xfd", b"\x00")
    msgs = rx.parse(junk + hb + hb[:7])
    assert [m.get_type() for m in msgs] == ["HEARTBEAT"]
    assert rx.n_bad > 0
    assert [m.get_type() for m in rx.parse(hb[7:])] == ["HEARTBEAT"]  # a packet split across reads


def test_nav_sensor_and_node_geodesy_agree():
    """What the node computes from the nav sensor's GLOBAL_POSITION_INT is where the ship is."""
    from holdfast_sil.transport.node import NodeCore
    node = NodeCore(None, 1_000_000, "double", datum=DEFAULT_DATUM)
    try:
        nav = NavSensor(datum=DEFAULT_DATUM)
        rng = random.Random(9)
        t_us = 1_000_000
        for _ in range(20):
            t_us += 100_000
            eta = (rng.uniform(-500, 500), rng.uniform(-500, 500), rng.uniform(-math.pi, math.pi))
            nu = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-0.01, 0.01))
            node.rx_mavlink(nav.encode(t_us * 1e-6, eta, nu), t_us)
            n = node.node.nav
            assert float(n.x_m) == pytest.approx(eta[0], abs=0.006)
            assert float(n.y_m) == pytest.approx(eta[1], abs=0.006)
            assert float(n.psi_rad) == pytest.approx(eta[2], abs=1e-6)
            c, s_ = math.cos(eta[2]), math.sin(eta[2])
            assert float(n.vn_m_s) == pytest.approx(nu[0] * c - nu[1] * s_, abs=0.0051)  # 1 cm/s quantisation
            assert float(n.ve_m_s) == pytest.approx(nu[0] * s_ + nu[1] * c, abs=0.0051)
            assert float(n.r_rad_s) == pytest.approx(nu[2], abs=1e-7)
        assert node.node.n_nav_rejected == 0 and node.node.n_nav_ok == 40
    finally:
        node.close()
