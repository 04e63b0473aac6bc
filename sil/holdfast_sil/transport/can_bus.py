"""CAN buses behind python-can's ``BusABC``: one constructor for the three backends holdfast uses.

===============  =============================================  ==================================================
kind             what it is                                     where it works
===============  =============================================  ==================================================
``virtual``      python-can's in-process bus (queues)           anywhere; one process only; the default
``socketcan``    the kernel's SocketCAN (``vcan0``, ``can0``)   a kernel with CAN (the test VM: tools/vm/vm-run)
``udp_multicast`` python-can's frames-over-IP-multicast bus      between processes, **only in a private network
                                                                namespace** (refused elsewhere, see below)
===============  =============================================  ==================================================

Multicast must never leave the machine. ``open_bus("udp_multicast")`` refuses to open unless the process is in a
network namespace whose only interface is the loopback (``unshare --net``; :func:`netns_command` builds the
command line), and it sets the multicast TTL to 0 so that even a mis-routed datagram is not forwarded.

Every backend delivers a sender's own frames back to it on udp_multicast (and on virtual/socketcan when asked);
callers that share a channel filter their own identifiers (the node transmits commands and receives feedback).
There is no flow control on any of them: whoever opens a bus drains it every period.
"""

from __future__ import annotations

import os
import shlex
from pathlib import Path

import can

BUS_KINDS = ("virtual", "socketcan", "udp_multicast")

#: default channel per kind
DEFAULT_CHANNEL = {"virtual": "holdfast", "socketcan": "vcan0", "udp_multicast": "239.255.74.70"}
#: UDP port of the udp_multicast bus (python-can's default is 43113; ours keeps other users' buses apart)
UDP_MULTICAST_PORT = 43170


class TransportUnavailable(RuntimeError):
    """The requested transport cannot run here (no such interface, not in a private namespace, ...)."""


def in_private_netns() -> bool:
    """True when the only network interface this process can see is the loopback (a fresh ``unshare --net``)."""
    # /proc/self/net/dev belongs to the caller's network namespace (/sys/class/net shows the namespace that
    # mounted sysfs, which after `unshare --net` is still the host's).
    try:
        lines = Path("/proc/self/net/dev").read_text().splitlines()[2:]
    except OSError:
        return False
    names = {ln.split(":", 1)[0].strip() for ln in lines if ":" in ln}
    return names == {"lo"}


def _netdev_exists(name: str) -> bool:
    try:
        lines = Path("/proc/self/net/dev").read_text().splitlines()[2:]
    except OSError:
        return False
    return any(ln.split(":", 1)[0].strip() == name for ln in lines if ":" in ln)


def netns_setup_script() -> str:
    """Shell commands that prepare a fresh network namespace for udp_multicast (loopback up, multicast on lo)."""
    return "ip link set lo up && ip route add 224.0.0.0/4 dev lo"


def netns_command(argv: list[str]) -> list[str]:
    """Command line running argv in a new private network namespace ready for udp_multicast (needs root or a
    user namespace: ``unshare --net --map-root-user`` is used when not root)."""
    unshare = ["unshare", "--net"] if os.geteuid() == 0 else ["unshare", "--net", "--map-root-user"]
    script = f"{netns_setup_script()} && exec {shlex.join(argv)}"
    return [*unshare, "--", "sh", "-c", script]


def open_bus(kind: str = "virtual", channel: str | None = None, *, receive_own_messages: bool = False,
             fd: bool = False) -> can.BusABC:
    """Open a CAN bus of the given kind (see the module table); the caller shuts it down.

    Raises :class:`TransportUnavailable` when the backend cannot run here, ``ValueError`` for an unknown kind.
    """
    if kind not in BUS_KINDS:
        raise ValueError(f"unknown CAN bus kind {kind!r}: expected one of {', '.join(BUS_KINDS)}")
    chan = channel or DEFAULT_CHANNEL[kind]
    if kind == "virtual":
        return can.Bus(interface="virtual", channel=chan, receive_own_messages=receive_own_messages)
    if kind == "socketcan":
        if not _netdev_exists(chan):
            raise TransportUnavailable(f"no CAN interface {chan} (inside the VM: tools/vm/vm-run)")
        try:
            return can.Bus(interface="socketcan", channel=chan, receive_own_messages=receive_own_messages, fd=fd)
        except (OSError, can.CanError) as exc:
            raise TransportUnavailable(f"cannot open SocketCAN {chan}: {exc}") from exc
    # udp_multicast
    if not in_private_netns():
        raise TransportUnavailable("udp_multicast runs only in a private network namespace whose only interface is "
                                   "lo (run under `unshare --net`, see holdfast_sil.transport.netns_command)")
    if receive_own_messages:
        raise ValueError("udp_multicast always delivers own frames; receive_own_messages cannot be set")
    try:
        return can.Bus(interface="udp_multicast", channel=chan, port=UDP_MULTICAST_PORT, hop_limit=0, fd=fd)
    except (OSError, can.CanError) as exc:
        raise TransportUnavailable(f"cannot open udp_multicast {chan}: {exc} (is 224.0.0.0/4 routed to lo?)") from exc


def drain(bus: can.BusABC, limit: int = 10_000) -> list[can.Message]:
    """Every frame waiting on bus, without blocking (at most limit frames, so a flooded bus cannot stall a period)."""
    out: list[can.Message] = []
    for _ in range(limit):
        msg = bus.recv(timeout=0.0)
        if msg is None:
            break
        out.append(msg)
    return out
