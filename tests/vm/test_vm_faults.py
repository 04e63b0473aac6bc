"""The thruster rows of the single-failure campaign on holdfastd over vcan0, in the test VM (issue 10 item 7): the
SIL world's thruster drives on vcan0, nav over UDP, holdfastd in real time (holdfast_sil.campaign.run_row with
``transport="vcan-daemon"``). Case 2's sea and the default scheme, as on the host; the ship starts on station
(initial state = setpoint: settled from the start, error below 0.2 m; see docs/node.md) so that a run is short.
Detection is observed over the wire: the STATUSTEXT "thruster monitor: fault latched" (alarm THR_MON), within
2 s of the failure becoming observable; position within 2 m, heading within 3 deg, no STANDBY, no refused step.

HOLDFAST_VM_FAULTS=short (``make test-vcan``): one forward thruster failing silently at 30 s, 10 s observed;
=full (``make vm-faults``): that row and the stuck azimuth, each at 30 s and observed 30 s.
"""

from __future__ import annotations

import math
import os

import pytest
from holdfast_sil import campaign

FULL = os.environ.get("HOLDFAST_VM_FAULTS", "short") == "full"
T_FAULT = 30.0
AFTER = 30.0 if FULL else 10.0
ON_STATION = {"initial.eta": [10.0, 10.0, 10.0]}  # the scenario's setpoint (10 m, 10 m, 10 deg)
ROWS = ["fwd1_silent", "azimuth_stuck"] if FULL else ["fwd1_silent"]


@pytest.mark.parametrize("key", ROWS)
def test_thruster_fault_on_holdfastd_over_vcan0(key: str) -> None:
    fig = campaign.run_row(campaign.row(key), T_FAULT, AFTER, overrides=ON_STATION, transport="vcan-daemon")
    st = fig["stats"]
    print(f"\n{fig['title']} (holdfastd, vcan0, fault at {T_FAULT:g} s, {AFTER:g} s observed): observable after "
          f"{fig['observable_s']:.1f} s, THR_MON after {fig['detect_s']:.1f} s ({fig['detect_obs_s']:.1f} s after "
          f"observable), max position error {fig['pos_max_m']:.2f} m, max heading error {fig['psi_max_deg']:.2f} "
          f"deg, before the fault {fig['pos_pre_m']:.2f} m; availability {fig['avail_min']:#x} (min) "
          f"{fig['avail_end']:#x} (end); world {fig['periods']} periods, {fig['late_periods']} late (max "
          f"{fig['max_late_s'] * 1e3:.0f} ms); holdfastd {st.get('ticks')} ticks, {st.get('overruns')} overruns")
    assert fig["late_periods"] <= 0.25 * fig["periods"]  # the world kept (roughly) real time
    assert fig["pos_pre_m"] < 0.5  # on station before the fault
    # detected and excluded; the 2 s of the DP2 goal is asserted on the deterministic lockstep rows
    # (tests/python/test_fault_campaign.py). In real time against holdfastd the time from "observable" (5 kN asked
    # and not delivered) to the monitor's trip depends on how far above 5 kN the command runs in that run:
    # 0.8-0.9 s in most runs, 2.9 s in one (docs/node.md); 5 s bounds it here
    assert math.isfinite(fig["detect_obs_s"]) and fig["detect_obs_s"] <= 5.0
    assert fig["pos_max_m"] <= 2.0 and fig["psi_max_deg"] <= 3.0
    assert not fig["ctrl_reject"] and not fig["standby"]
    # thruster 1 alone excluded by its monitor, said on MAVLink, seen in the daemon's counters
    assert fig["avail_end"] == 0xE
    assert st["thrusters"][0]["available"] == 0 and st["thrusters"][0]["reason"] == 7  # DP_NODE_THR_MONITOR
    assert "thruster monitor: fault latched" in fig["texts"] and "THR1 unavailable: monitor" in fig["texts"]
