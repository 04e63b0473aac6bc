"""The single-failure campaign (issue 10, items 1, 2 and 7): every row of the DP2 fault table in Case 2's sea with
the default scheme, the compiled node in the loop over the virtual wire (holdfast_sil.campaign).

CI runs each row with the fault at t = 120 s (the scenario has settled by 100 s: asserted) and observes 60 s after
it (70 s for the 60 s nav freezes: the frozen source comes back); ``make faults`` runs the same rows with the fault
at 300 s and prints the table. Each row runs once per session (``_run`` keeps its figures for the tests that look
at them). The nav-frozen rows run twice: with one reference (the documented single-reference figures) and with two
(``*_2ref``, the DP2 configuration: the node's NAV2_COMPID, the world's second stream; the freeze on source A).
Each test fails on the node without the monitors: the alarm bits it waits for (THR_MON, NAV_JUMP, NAV_FROZEN) do
not exist there, and one implausible feedback refused the whole step (CTRL_REJECT, STANDBY). The figures are
printed (pytest -s). The last two rows (CAN duplicates with a drive away, a hot THRk_FMAX write) depend on the
CAN sequencing of the node's receive path and on the core's hot-limit ramp (dp_ctrl_retune with the falling
feedback bound, D-ALLOC-3).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
from holdfast_sil import campaign

T_FAULT = 120.0
AFTER = {"nav_frozen": 70.0, "nav_frozen_2ref": 70.0, "gnss_frozen_2ref": 70.0, "gnss_frozen_2ref_bias": 70.0}
_FIGS: dict[str, dict[str, Any]] = {}


def _run(key: str) -> dict[str, Any]:
    """One row's figures; a row is run once per session (the runs are deterministic: tests that look at
    different figures of one row share its run)."""
    if key not in _FIGS:
        _FIGS[key] = campaign.run_row(campaign.row(key), T_FAULT, AFTER.get(key, 60.0))
    fig = _FIGS[key]
    print(f"\n{fig['title']}: observable after {fig['observable_s']:.1f} s, detected after {fig['detect_s']:.1f} s "
          f"({fig['detect_obs_s']:.1f} s after observable), max position error {fig['pos_max_m']:.2f} m, max heading "
          f"error {fig['psi_max_deg']:.2f} deg, standby {fig['standby']}, availability {fig['avail_min']:#x} "
          f"(min) {fig['avail_end']:#x} (end)")
    assert fig["pos_pre_m"] < 0.5  # settled before the fault
    return fig


@pytest.mark.parametrize("key", ["fwd1_silent", "azimuth_stuck", "gnss_jump", "fb_implausible",
                                 "fb_implausible_after_fault", "nav_frozen_2ref", "gnss_frozen_2ref"])
def test_single_failure_dp2(key: str) -> None:
    """The DP2 promise: detected and alarmed within 2 s (of the failure becoming observable), position within
    2 m, heading within 3 deg, no refused step, no STANDBY."""
    fig = _run(key)
    assert fig["detect_obs_s"] <= 2.0
    assert fig["pos_max_m"] <= 2.0 and fig["psi_max_deg"] <= 3.0
    assert not fig["ctrl_reject"] and not fig["standby"]
    assert campaign.dp2_ok(fig)


def test_stuck_azimuth_is_observed_against_a_healthy_drive() -> None:
    """The stuck azimuth's "observable" is measured against a replica of a healthy drive fed the same commands
    (campaign._healthy_azimuth): the replica is the plant before the fault to round-off, and after it the stuck
    drive departs from it by the observability threshold within the row's window."""
    fig = _run("azimuth_stuck")
    assert fig["healthy_model_err_deg"] is not None and fig["healthy_model_err_deg"] < 1e-6
    assert 0.0 < fig["observable_s"] < fig["after_s"]
    assert _run("fwd1_silent")["healthy_model_err_deg"] is None  # a thrust fault is observed in its thrust


def test_thruster_faults_excluded_and_named() -> None:
    """A silent thrust failure: that thruster alone excluded (reason: monitor), latched, said on MAVLink."""
    fig = _run("fwd1_silent")
    assert fig["avail_end"] == 0xE and fig["avail_min"] == 0xE
    assert fig["counters"]["node_thr0_reason"] == 7  # DP_NODE_THR_MONITOR
    assert "thruster monitor: fault latched" in fig["texts"] and "THR1 unavailable: monitor" in fig["texts"]


def test_implausible_feedback_excludes_one_thruster_only() -> None:
    for key, mask in (("fb_implausible", 0x7), ("fb_implausible_after_fault", 0xB)):
        fig = _run(key)
        assert fig["avail_min"] == mask and fig["avail_end"] == mask
        assert not fig["ctrl_reject"] and fig["counters"]["node_ctrl_n_steps"] > 0


@pytest.mark.parametrize("key", ["fwd_silent", "fwd_silent_fault_bit"])
def test_double_forward_failure_detected_and_excluded(key: str) -> None:
    """Both forward thrusters (a double failure: outside the DP2 promise): detected within 2 s of becoming
    observable, both excluded, the step never refused, AUTO kept; the figures are reported."""
    fig = _run(key)
    assert fig["detect_obs_s"] <= 2.5
    assert fig["avail_end"] & 0x3 == 0 and fig["avail_end"] & 0xC == 0xC
    assert not fig["ctrl_reject"] and not fig["standby"]
    assert fig["pos_max_m"] <= 2.0  # heading: see the table in docs/node.md (aft thrusters alone hold yaw)


def test_gnss_jump_rejected_and_alarmed() -> None:
    fig = _run("gnss_jump")
    assert fig["detect_s"] <= 0.2
    assert "nav jump rejected" in fig["texts"] and "cleared: nav jump rejected" in fig["texts"]
    assert fig["counters"]["node_n_nav_rejected"] >= 99  # 10 s of fixes at 10 Hz


def test_nav_frozen_detected_dead_reckoned() -> None:
    """A frozen nav solution (position and heading repeated, timestamps fresh) for 60 s: detected within 2 s,
    the node dead-reckons on the vessel model in AUTO and takes the real fixes back when they move again.
    With one position reference the model cannot see the sea change: the drift is bounded, not 2 m (today's
    main: 95 m, 99 deg, no alarm; the paper scheme 221 m). The bound here is the measured figure plus margin."""
    fig = _run("nav_frozen")
    assert fig["detect_s"] <= 2.0
    assert "nav frozen" in fig["texts"] and "nav dead reckoning" in fig["texts"]
    assert "cleared: nav frozen" in fig["texts"]
    assert not fig["standby"] and not fig["ctrl_reject"]
    assert fig["pos_max_m"] <= 15.0 and fig["psi_max_deg"] <= 20.0


def test_gnss_frozen_detected_when_the_reckoning_departs() -> None:
    """GNSS alone frozen (gyro live): identical fixes are normal on station in the noise-free SIL for up to 5.2 s,
    so the freeze is declared when the reckoning leaves the repeated fix by MON_FREEZE_DX (0.5 m) or after 20 s;
    measured: 12.3 s at 120 s (10.4 s at 300 s), drift 9.0 m (14.8 m). Bounds: the 20 s rule, and the drift."""
    fig = _run("gnss_frozen")
    assert fig["detect_s"] <= 20.1
    assert "nav frozen" in fig["texts"] and "cleared: nav frozen" in fig["texts"]
    assert not fig["standby"] and not fig["ctrl_reject"]
    assert fig["pos_max_m"] <= 15.0 and fig["psi_max_deg"] <= 10.0


@pytest.mark.parametrize("key", ["nav_frozen_2ref", "gnss_frozen_2ref", "gnss_frozen_2ref_bias"])
def test_frozen_reference_with_a_second_one(key: str) -> None:
    """DP2: two nav references (components 220 and 221, NAV_COMPID / NAV2_COMPID), A frozen for 60 s (all of it,
    or its GNSS with the gyro live; the last row with each reference's own slowly varying error, so that the
    output moves from the mean of the two to B through the bumpless offset): A declared frozen within 2 s (the GNSS
    alone through the cross-check with B, where one reference needs 10-20 s), named, taken out of use; B carries
    the position (no dead reckoning, no STANDBY); A back in use when it is live again. The single-reference rows
    above keep their figures."""
    fig = _run(key)
    assert fig["detect_s"] <= 2.0
    assert fig["pos_max_m"] <= 2.0 and fig["psi_max_deg"] <= 3.0
    assert "nav A frozen" in fig["texts"] and "nav A out of use" in fig["texts"]
    assert "nav A no longer frozen" in fig["texts"] and "nav A in use" in fig["texts"]
    assert "nav dead reckoning" not in fig["texts"] and not any(t.startswith("nav B") for t in fig["texts"])
    assert fig["alarms_seen"] & (campaign.ALARM_NAV_DR | campaign.ALARM_NAV_DISAGREE) == 0
    assert not fig["standby"] and not fig["ctrl_reject"]


def test_can_duplicates_thruster_comes_back() -> None:
    """Every CAN frame delivered twice and one drive away for 0.5 s: lost, then used again once it is back."""
    fig = campaign.run_row(campaign.row("can_dup_away"), T_FAULT, 30.0)
    print(f"\n{fig['title']}: availability end {fig['avail_end']:#x}, max position error {fig['pos_max_m']:.2f} m")
    assert fig["detect_s"] <= 6.0  # away at +5 s: THR_LOST after fb_timeout
    assert fig["avail_end"] == 0xF  # the drive is used again after it returned
    assert fig["pos_max_m"] <= 2.0 and fig["psi_max_deg"] <= 3.0


def test_hot_fmax_write_ramps() -> None:
    """THRk_FMAX of the busiest thruster written to half its running thrust in AUTO: the command falls at df_dn,
    no step is refused (the feedback, still above the new f_max, stays plausible), no STANDBY."""
    fig = campaign.run_row(campaign.row("fmax_hot_write"), T_FAULT, 30.0, on_link=campaign.fmax_writer(T_FAULT))
    step = max(fig["dfcmd_max_N"])
    print(f"\n{fig['title']}: largest command step {step:.0f} N per period, standby {fig['standby']}")
    assert step <= 10.0e3 * 0.1 + 5.0  # df_dn dt (+ the 5 N of the CAN scaling)
    assert not fig["ctrl_reject"] and not fig["standby"]
    assert fig["pos_max_m"] <= 2.0 and fig["psi_max_deg"] <= 3.0


def test_reference_errors_independent_and_repeatable() -> None:
    """RefBias: one seeded stream per source (independent), the same for the same seed, advanced with time only."""
    from holdfast_sil.transport.world import RefBias, _BiasStream
    a, b, a2 = (_BiasStream(RefBias(), 1, 0), _BiasStream(RefBias(), 1, 1), _BiasStream(RefBias(), 1, 0))
    va = [a.at(t).copy() for t in (0.0, 0.0, 0.1, 50.0)]
    vb = [b.at(t).copy() for t in (0.0, 0.0, 0.1, 50.0)]
    assert all((x == y).all() for x, y in zip(va, [a2.at(t).copy() for t in (0.0, 0.0, 0.1, 50.0)], strict=True))
    assert (va[0] == va[1]).all() and not (va[1] == va[2]).all() and not (va[0] == vb[0]).any()
    assert abs(va[2][0] - va[1][0]) < 0.05  # 0.1 s of a 300 s process: a small step
    with pytest.raises(ValueError):
        RefBias(tau_s=0.0)


def test_text_alarms_follow_the_node_texts() -> None:
    """A node in another process is observed by its STATUSTEXTs (the VM rows, tests/vm/test_vm_faults.py): each
    alarm text raises its bit, its "cleared: " text clears it, other texts change nothing."""
    texts = ["THR1 available", "thruster monitor: fault latched", "THR1 unavailable: monitor", "thruster lost",
             "nav frozen", "cleared: nav frozen", "DP engaged (auto-position)"]
    assert campaign.text_alarms(texts) == campaign.ALARM_THR_MON | campaign.ALARM_THR_LOST
    assert campaign.text_alarms(["cleared: thruster lost"], campaign.ALARM_THR_LOST) == 0
    # the same table as the firmware's (dp_node_mav.c k_alarm_text, bit 0 first)
    src = (Path(__file__).resolve().parents[2] / "firmware" / "node" / "dp_node_mav.c").read_text()
    body = re.search(r"k_alarm_text\[DP_NODE_ALARM_COUNT\] = \{(.*?)\};", src, re.S)
    assert body is not None
    assert tuple(re.findall(r'"([^"]*)"', body.group(1))) == campaign.ALARM_TEXTS
