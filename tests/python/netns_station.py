"""Run inside a private network namespace by test_transport_netns.py (not a test module itself):

    unshare --net -- sh -c 'ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec python netns_station.py S'

The node runs as its own process (holdfast_sil.transport.nodehost) on python-can's udp_multicast bus, the SIL
world in this process, both in real time; a pymavlink ground station on UDP downloads parameters and moves the
setpoint. Prints one JSON line with what the test checks.
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np
from holdfast_sil import scenario, sim
from holdfast_sil.transport import DaemonLink
from holdfast_sil.transport.can_bus import in_private_netns


def main() -> int:
    duration = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
    if not in_private_netns():
        print(json.dumps({"error": "not in a private network namespace"}))
        return 2
    scn = scenario.build({"name": "netns-station", "duration_s": duration, "seed": 5, "physics_hz": 50.0,
                          "initial": {"eta": [10.0, 10.0, 10.0]}, "setpoint": {"eta_d": [10.0, 10.0, 10.0]},
                          "sea": {"case": "1"}, "thrusters": {"apply": "thrusters"}})
    link = DaemonLink(scn.ctrl_cfg, len(scn.specs), "double", program="nodehost", can_kind="udp_multicast",
                      step_setpoint=False)  # the GCS moves the setpoint at the node's SP_SPEED
    out: dict[str, object] = {}
    try:
        gcs = link.attach_gcs()
        target = (10.5, 10.0, math.radians(10.0))

        def script(t: float) -> None:
            gcs.poll()
            if abs(t - 0.5) < 1e-6:
                gcs.request_params()
            elif abs(t - 5.0) < 1e-6:
                out["heartbeat_type"] = None if gcs.heartbeat is None else int(gcs.heartbeat.type)
                out["params"] = len(gcs.params)
                out["param_count"] = gcs.param_count
                gcs.reposition(*target)

        link.on_period = script
        res = sim.run(scn, link=link)
        stats = link.stop()
        e = res.eta - np.array(target)
        late = res.t >= duration - 5.0
        out.update(
            start_err_m=float(np.hypot(*(res.eta[0, :2] - np.array(target[:2])))),
            end_err_max_m=float(np.hypot(e[late, 0], e[late, 1]).max()),
            reposition_ack=gcs.ack_for(192),  # MAV_CMD_DO_REPOSITION
            late_periods=link.late, periods=link.k, engage_periods=link.n_engage_periods,
            node_ticks=int(stats.get("ticks", 0)), node_overruns=int(stats.get("overruns", 0)),
            stop_frames=int(stats.get("stop_frames", 0)),
            drive_cmd_ok=link.world.drives.counters()["cmd_ok"],
            last_enable=[d.enable for d in link.world.drives.drives],
            node_nav_ok=int(stats.get("node", {}).get("n_nav_ok", 0)))
    finally:
        link.close()
    print("NETNS-RESULT " + json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
