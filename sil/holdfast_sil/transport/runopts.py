"""``holdfast-sil run --transport KIND [--gcs CONNECTION]``: the link a command-line run uses.

A transport that needs a private network namespace (``udp-multicast``) runs only in one: when the command is not
in one, it re-executes itself under ``unshare --net`` (loopback up, 224.0.0.0/4 routed to lo), so multicast never
leaves the machine. With ``--gcs`` a lockstep run is paced to real time so that a human at the ground station
sees real motion.
"""

from __future__ import annotations

import os
import sys

from ..link import TRANSPORTS, ControllerLink, LinkError, make_link
from ..scenario import Scenario
from .can_bus import in_private_netns, netns_command

_NETNS_MARK = "HOLDFAST_IN_NETNS"


def reexec_in_netns() -> None:
    """Replace this process by itself inside a new private network namespace (never returns)."""
    if os.environ.get(_NETNS_MARK):
        raise LinkError("udp-multicast: still not in a private network namespace after unshare")
    os.environ[_NETNS_MARK] = "1"
    argv = netns_command([sys.executable, "-m", "holdfast_sil", *sys.argv[1:]])
    os.execvp(argv[0], argv)


def open_link(kind: str, scn: Scenario, variant: str, gcs: str | None, operator: bool = True,
              nav_protocol: str = "mavlink") -> ControllerLink:
    """The run's link; operator=False: the built-in operator never engages (a ground station does);
    nav_protocol "nmea": the nav sensors on NMEA 0183 (virtual, vcan: lines of their own; vcan-daemon: datagrams to
    holdfastd's --nmea-udp port)."""
    t = TRANSPORTS[kind]
    if not t.wire:
        if not gcs and operator:
            return make_link(kind, scn.ctrl_cfg, len(scn.specs), variant)
        wires = [k for k, w in TRANSPORTS.items() if w.wire]
        what = "--gcs" if gcs else "--no-operator"
        raise LinkError(f"{what} needs the node on a wire: --transport {', '.join(wires[:-1])} or {wires[-1]} "
                        f"(the {kind} link calls the control core directly and speaks no MAVLink)")
    if nav_protocol != "mavlink" and not (t.module == "holdfast_sil.transport.lockstep" or
                                          t.options.get("program") == "holdfastd"):
        raise LinkError(f"--nav-protocol {nav_protocol}: the node transports virtual, vcan and vcan-daemon "
                        f"(holdfastd's --nmea-udp) only; {kind} takes nav on MAVLink")
    if t.needs == "netns" and not in_private_netns():
        reexec_in_netns()
    from ..sim import node_lag_params
    options: dict[str, object] = {"gcs": gcs, "engage": operator}
    lags = node_lag_params(scn)  # the sensors' latencies, for a node running the estimator
    if lags:
        options["node_params"] = lags
    if nav_protocol != "mavlink":
        options["nav_protocol"] = nav_protocol
    if gcs and t.lockstep:
        options["realtime"] = True
    return make_link(kind, scn.ctrl_cfg, len(scn.specs), variant, **options)
