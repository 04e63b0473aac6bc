"""The single-failure campaign: every fault of the DP2 table, the node in the loop over the virtual wire.

Each row runs Case 2's sea with the default scheme (``case2-ftc-ado-ads-kchi-half``), the compiled node behind
python-can ``virtual`` and in-memory MAVLink (:class:`~holdfast_sil.transport.WireLink`), and injects one fault at
``t_fault`` after the ship has settled (the scenario settles within 100 s: error below 0.15 m from then on). It
measures, from the fault on:

* ``detect_s``: time from the fault to the first node tick with one of the row's alarm bits raised;
* ``pos_max_m``: largest horizontal distance of the true position from the setpoint;
* ``psi_max_deg``: largest heading error;
* row-specific figures (thrusters excluded, standby, the command's largest step per period).

The DP2 goal (issue 10): detected and alarmed within 2 s, position within 2 m, heading within 3 deg. Run the full
campaign with ``python -m holdfast_sil.campaign`` (``make faults``: fault at 300 s); the tests
(tests/python/test_fault_campaign.py) run the same rows with the fault at 120 s.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import scenario, sim
from .angles import wrap_pi
from .thrusters import Thrusters
from .transport import WireFault, WireLink, WirePlan
from .transport.world import RefBias

SCENARIO = "case2-ftc-ado-ads-kchi-half"
OBS_F_N = 5.0e3     # a thrust error the failure must make before it is observable, N
OBS_A_DEG = 10.0    # likewise for the azimuth, deg

# node alarm bits (firmware/node/dp_node.h)
ALARM_NAV_STALE = 1 << 0
ALARM_NAV_TIMEOUT = 1 << 1
ALARM_THR_LOST = 1 << 3
ALARM_NO_THRUSTER = 1 << 4
ALARM_CTRL_REJECT = 1 << 5
ALARM_SATURATED = 1 << 6
ALARM_STORE = 1 << 8
ALARM_THR_MON = 1 << 9
ALARM_NAV_JUMP = 1 << 10
ALARM_NAV_FROZEN = 1 << 11
ALARM_NAV_DR = 1 << 12
ALARM_NAV_DISAGREE = 1 << 15
#: each bit's STATUSTEXT (dp_node_mav.c k_alarm_text), bit 0 first; a clear is "cleared: " + the text
ALARM_TEXTS = ("nav stale: holding thrust", "nav timeout: standby", "nav input rejected", "thruster lost",
               "no thruster available", "control input rejected", "thrust saturated", "unsigned write refused",
               "parameter store fault", "thruster monitor: fault latched", "nav jump rejected", "nav frozen",
               "nav dead reckoning", "consequence: a single failure would not hold",
               "nav estimator stale: predicting", "nav sources disagree")


@dataclass
class Row:
    """One fault: thruster faults (scenario ``thrusters.faults``) and wire faults, times relative to the fault."""

    key: str
    title: str
    alarms: int                                   # bits that count as "detected and alarmed"
    thr_faults: list[dict[str, Any]] = field(default_factory=list)
    wire: list[dict[str, Any]] = field(default_factory=list)
    after_s: float = 60.0                         # observed after the fault
    single: bool = True                           # a single failure (the DP2 promise applies)
    needs: str = ""                               # another change this row's full pass depends on
    nav_refs: int = 1                             # nav references the world sends (2: DP2, NAV2_COMPID)
    ref_bias: bool = False                        # each reference with its own error (transport.RefBias())


ROWS: list[Row] = [
    Row("fwd_silent", "both forward thrusters fail silently (READY, f = 0)", ALARM_THR_MON,
        thr_faults=[{"thruster": 0, "kind": "fail_zero"}, {"thruster": 1, "kind": "fail_zero"}], single=False),
    Row("fwd_silent_fault_bit", "the same, drives report FAULT 0.5 s later", ALARM_THR_MON | ALARM_THR_LOST,
        thr_faults=[{"thruster": 0, "kind": "fail_zero"}, {"thruster": 1, "kind": "fail_zero"}],
        wire=[{"kind": "drive_fault", "thruster": 0, "dt": 0.5}, {"kind": "drive_fault", "thruster": 1, "dt": 0.5}],
        single=False),
    Row("fwd1_silent", "one forward thruster fails silently", ALARM_THR_MON,
        thr_faults=[{"thruster": 0, "kind": "fail_zero"}]),
    Row("azimuth_stuck", "one azimuth stuck, silent", ALARM_THR_MON,
        thr_faults=[{"thruster": 0, "kind": "stuck_azimuth"}]),
    Row("nav_frozen", "nav frozen for 60 s (same fix repeated, fresh timestamps), single reference",
        ALARM_NAV_FROZEN, wire=[{"kind": "nav_freeze", "dt": 0.0, "until": 60.0}], after_s=90.0,
        needs="a second reference"),
    Row("nav_frozen_2ref", "nav A frozen for 60 s, two references (DP2)", ALARM_NAV_FROZEN,
        wire=[{"kind": "nav_freeze", "dt": 0.0, "until": 60.0, "source": 0}], after_s=90.0, nav_refs=2),
    Row("gnss_frozen", "GNSS frozen for 60 s (position repeated, gyro live), single reference", ALARM_NAV_FROZEN,
        wire=[{"kind": "gnss_freeze", "dt": 0.0, "until": 60.0}], after_s=90.0, needs="a second reference"),
    Row("gnss_frozen_2ref", "GNSS A frozen for 60 s (gyro live), two references (DP2)", ALARM_NAV_FROZEN,
        wire=[{"kind": "gnss_freeze", "dt": 0.0, "until": 60.0, "source": 0}], after_s=90.0, nav_refs=2),
    Row("gnss_frozen_2ref_bias", "the same, each reference with its own error (0.3 m, 0.1 deg, 300 s)",
        ALARM_NAV_FROZEN, wire=[{"kind": "gnss_freeze", "dt": 0.0, "until": 60.0, "source": 0}], after_s=90.0,
        nav_refs=2, ref_bias=True),
    Row("gnss_jump", "GNSS +50 m for 10 s", ALARM_NAV_JUMP,
        wire=[{"kind": "nav_offset", "dt": 0.0, "until": 10.0, "dx_m": 50.0}]),
    Row("fb_implausible_after_fault", "feedback 100 kN (> 1.5 f_max) after the drive reported FAULT",
        ALARM_THR_LOST, wire=[{"kind": "drive_fault", "thruster": 2, "dt": 0.0},
                              {"kind": "fb_thrust", "thruster": 2, "dt": 1.0, "value": 100.0e3}]),
    Row("fb_implausible", "feedback 100 kN (> 1.5 f_max) from a READY drive", ALARM_THR_MON,
        wire=[{"kind": "fb_thrust", "thruster": 3, "dt": 0.0, "value": 100.0e3}]),
    Row("can_dup_away", "every CAN frame twice, thruster 2 away for 0.5 s", ALARM_THR_LOST,
        wire=[{"kind": "can_duplicate", "dt": 0.0}, {"kind": "thruster_silent", "thruster": 1, "dt": 5.0,
                                                     "until": 5.5}]),
    Row("fmax_hot_write", "f_max of the busiest thruster written to half its thrust in AUTO", 0),
]


def fmax_writer(t_fault: float) -> Callable[[WireLink], None]:
    """on_link for the fmax_hot_write row: at t_fault the operator writes THRk_FMAX = half the running thrust of
    the thruster that pushes hardest (the issue's 65 -> 45 kN at full thrust, scaled to what Case 2 asks for)."""
    def attach(link: WireLink) -> None:
        done = [False]

        def script(t: float) -> None:
            if done[0] or t + 1e-9 < t_fault:
                return
            thr = link.node.node.thr
            k = max(range(link.n_thr), key=lambda i: float(thr[i].f_cmd_N))
            link.world.op.set_param(f"THR{k + 1}_FMAX", max(1.0, 0.5 * float(thr[k].f_cmd_N)))
            link.fmax_written = (k, 0.5 * float(thr[k].f_cmd_N))  # type: ignore[attr-defined]
            done[0] = True
        link.on_period = script
    return attach


def row(key: str) -> Row:
    for r in ROWS:
        if r.key == key:
            return r
    raise KeyError(key)


def _plan(r: Row, t_fault: float) -> WirePlan:
    faults = []
    for w in r.wire:
        kw = {k: v for k, v in w.items() if k not in ("kind", "dt", "until")}
        until = w.get("until")
        faults.append(WireFault(w["kind"], t_fault + float(w["dt"]),
                                None if until is None else t_fault + float(until), **kw))
    return WirePlan(faults)


def text_alarms(texts: list[str], alarms: int = 0) -> int:
    """The alarm bits after the STATUSTEXTs ``texts`` (in arrival order), starting from ``alarms``: how a node in
    another process is observed (its alarm bits are not on the wire; each raise and clear is a STATUSTEXT)."""
    for text in texts:
        for b, name in enumerate(ALARM_TEXTS):
            if text == name:
                alarms |= 1 << b
            elif text == "cleared: " + name:
                alarms &= ~(1 << b)
    return alarms


def _observe_daemon(link: Any, ticks: list[tuple[float, int, int, int]]) -> None:
    """Log (t, alarms, availability, mode) once per period of a node in another process (``vcan-daemon``): the
    alarms from its STATUSTEXTs, availability and mode from its CAN status frame. A period's entry is what arrived
    before the period began, i.e. up to one period (0.1 s) after the node's tick: detection times read up to 0.1 s
    longer than in process."""
    inner = link.on_period
    seen = [0, 0]  # texts read, alarm bits

    def sample(t: float) -> None:
        texts = link.world.op.statustexts
        seen[1] = text_alarms([x for _, x in texts[seen[0]:]], seen[1])
        seen[0] = len(texts)
        st = link.world.drives.node_status
        if st is not None:
            ticks.append((t, seen[1], int(st["AVAIL_MASK"]), int(st["MODE"])))
        if inner is not None:
            inner(t)

    link.on_period = sample


def _healthy_azimuth(res: Any, i: int, t_fault: float, lead_s: float = 20.0) -> tuple[np.ndarray, float]:
    """Thruster i's azimuth had its drive stayed healthy: the plant's own law (thrusters.Thrusters.step, the same
    physics sub-steps) fed the run's commands from lead_s before the fault on. Returns the azimuth per control
    period (the actual one before that start) and, as a check of the replica, its largest difference from the
    actual azimuth before the fault, deg (0 to round-off: the drive was healthy then)."""
    scn = res.scenario
    t = res.t
    k0 = int(np.searchsorted(t, max(t_fault - lead_s, 0.0) - 1e-9))
    drive = Thrusters([scn.specs[i]], f=[float(res.f_act[k0, i])], alpha=[float(res.alpha_act[k0, i])])
    cmd_f = res.out["f_cmd_N"][:, i]
    cmd_a = res.out["alpha_cmd_rad"][:, i]
    h = scn.dt_s / scn.n_sub
    a_h = np.array(res.alpha_act[:, i], dtype=float)
    for k in range(k0, len(t) - 1):
        for _ in range(scn.n_sub):
            drive.step(h, [float(cmd_f[k])], [float(cmd_a[k])])
        a_h[k + 1] = drive.alpha[0]
    pre = (t >= t[k0]) & (t < t_fault - 1e-9)
    d = np.abs(wrap_pi(a_h[pre] - res.alpha_act[pre, i]))
    return a_h, float(np.degrees(d.max())) if d.size else 0.0


def run_row(r: Row, t_fault: float = 300.0, after_s: float | None = None,
            on_link: Callable[[Any], None] | None = None,
            overrides: dict[str, Any] | None = None, transport: str = "virtual") -> dict[str, Any]:
    """Run one row; returns its figures (see the module docstring). overrides: scenario overrides on top of the
    row's (e.g. ``{"initial.eta": [10.0, 10.0, 10.0]}``: start on station). transport: ``virtual`` (the node in
    process, lockstep; its alarm bits read after every tick) or ``vcan-daemon`` (holdfastd on vcan0 in real time,
    in the test VM; observed over the wire: :func:`_observe_daemon`)."""
    after = r.after_s if after_s is None else after_s
    dur = t_fault + after
    over: dict[str, Any] = {"duration_s": dur, **(overrides or {})}
    if r.thr_faults:
        over["thrusters.faults"] = [{**f, "t_s": t_fault} for f in r.thr_faults]
    scn = scenario.load_scenario(SCENARIO, over)
    ticks: list[tuple[float, int, int, int]] = []
    extra: dict[str, Any] = {}
    if transport == "virtual":
        link: Any = WireLink(scn.ctrl_cfg, len(scn.specs), "double", can_kind="virtual", plan=_plan(r, t_fault),
                             nav_sources=r.nav_refs, ref_bias=RefBias() if r.ref_bias else None)
        tick = link.node.tick

        def logged_tick(t_us: int) -> int:
            st = tick(t_us)
            ticks.append((link.k * link.dt_s, link.node.alarms, link.node.avail_mask, link.node.mode))
            return st

        link.node.tick = logged_tick  # type: ignore[method-assign]
        if on_link is not None:
            on_link(link)
    else:
        from .link import make_link
        link = make_link(transport, scn.ctrl_cfg, len(scn.specs), "double", plan=_plan(r, t_fault))
        if on_link is not None:
            on_link(link)
        _observe_daemon(link, ticks)
    try:
        res = sim.run(scn, link=link)
        if transport != "virtual":
            link.stop()
            extra = {"late_periods": link.late, "periods": link.k, "max_late_s": link.max_late_s,
                     "stats": link.stats}
        texts = list(link.world.op.statustexts)
        counters = link.counters()
    finally:
        link.close()
    tt = np.array([x[0] for x in ticks])
    alarms = np.array([x[1] for x in ticks])
    avail = np.array([x[2] for x in ticks])
    mode = np.array([x[3] for x in ticks])
    run = tt >= t_fault - 1e-9
    e = res.error()
    m = res.t >= t_fault - 1e-9
    pre = (res.t >= t_fault - 20.0) & (res.t < t_fault)
    hit = np.nonzero(run & ((alarms & r.alarms) != 0))[0] if r.alarms else np.array([], dtype=int)
    f_cmd = res.out["f_cmd_N"]
    dfc = np.abs(np.diff(f_cmd[m], axis=0)).max(axis=0) if m.sum() > 1 else np.zeros(f_cmd.shape[1])
    # a silent thruster failure is observable only once the thruster is asked for something it does not do, in
    # the quantity the fault acts on (the drive's own lag aside): thrust error > OBS_F_N for a thrust fault
    # (fail_zero, reduced_thrust), and for a stuck azimuth an azimuth more than OBS_A_DEG away from where a
    # healthy drive would be (_healthy_azimuth: the plant's own servo law fed the same commands). (A stuck
    # azimuth's thrust follows its command; counting its thrust lag made it "observable" 0.3 s after the fault,
    # seconds before its azimuth error showed. Against the command instead of a healthy drive, a command hunting
    # past the stuck azimuth at 10 deg/s made it "observable" for one period while a healthy drive, 0.5 s behind,
    # would have been 5 deg off too.)
    t_obs = t_fault
    healthy_err: float | None = None   # only a stuck azimuth has a healthy-drive replica
    if r.thr_faults:
        obs = np.zeros(res.t.shape, dtype=bool)
        for fl in r.thr_faults:
            i = int(fl["thruster"])
            if fl["kind"] == "stuck_azimuth":
                a_h, pre_err = _healthy_azimuth(res, i, t_fault)
                healthy_err = pre_err if healthy_err is None else max(healthy_err, pre_err)
                a_err = np.abs(wrap_pi(a_h - res.alpha_act[:, i]))
                obs |= m & (np.degrees(a_err) > OBS_A_DEG)
            else:
                obs |= np.abs(f_cmd[:, i] - res.f_act[:, i]) > OBS_F_N
        idx = np.nonzero(m & obs)[0]
        t_obs = float(res.t[idx[0]]) if idx.size else math.inf
    det_t = float(tt[hit[0]]) if hit.size else math.inf
    t_obs = min(t_obs, det_t) if math.isfinite(det_t) else t_obs  # detected before it showed (a FAULT bit)
    out: dict[str, Any] = {
        "key": r.key, "title": r.title, "t_fault": t_fault, "after_s": after,
        "detect_s": det_t - t_fault,
        "observable_s": t_obs - t_fault,
        "detect_obs_s": max(0.0, det_t - t_obs) if math.isfinite(t_obs) else math.inf,
        "healthy_model_err_deg": healthy_err,
        "pos_max_m": float(np.hypot(e[m, 0], e[m, 1]).max()),
        "psi_max_deg": float(np.degrees(np.abs(e[m, 2]).max())),
        "pos_pre_m": float(np.hypot(e[pre, 0], e[pre, 1]).max()) if pre.any() else math.nan,
        "standby": bool((mode[run] == 0).any()),
        "ctrl_reject": bool(((alarms[run] & ALARM_CTRL_REJECT) != 0).any()),
        "avail_end": int(avail[-1]),
        "avail_min": int(np.bitwise_and.reduce(avail[run])) if run.any() else 0,
        "alarms_seen": int(np.bitwise_or.reduce(alarms[run])) if run.any() else 0,
        "dfcmd_max_N": [float(x) for x in dfc],
        "texts": [t for _, t in texts],
        "counters": counters,
        "single": r.single, "needs": r.needs, "has_alarm": bool(r.alarms), "nav_refs": r.nav_refs,
        "transport": transport, **extra,
    }
    return out


def dp2_ok(fig: dict[str, Any]) -> bool:
    """The DP2 goal for one row's figures."""
    return ((not fig["has_alarm"] or fig["detect_obs_s"] <= 2.0) and fig["pos_max_m"] <= 2.0 and
            fig["psi_max_deg"] <= 3.0 and not fig["ctrl_reject"] and not fig["standby"])


def table(figs: list[dict[str, Any]]) -> str:
    lines = ["| fault | observable after | detected after (from observable) | max position error | "
             "max heading error | standby | DP2 goal |", "|---|---|---|---|---|---|---|"]
    for f in figs:
        det = "n/a" if not f["has_alarm"] else (
            "-" if math.isinf(f["detect_s"]) else f"{f['detect_s']:.1f} s ({f['detect_obs_s']:.1f} s)")
        obs = "-" if math.isinf(f["observable_s"]) else f"{f['observable_s']:.1f} s"
        goal = "met" if dp2_ok(f) else ("not met" + (f" (needs {f['needs']})" if f["needs"] else ""))
        if not f["single"]:
            goal = "double failure: " + goal
        lines.append(f"| {f['title']} | {obs} | {det} | {f['pos_max_m']:.2f} m | {f['psi_max_deg']:.2f} deg | "
                     f"{'yes' if f['standby'] else 'no'} | {goal} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--t-fault", type=float, default=300.0, help="fault time, s (default 300)")
    ap.add_argument("--rows", default="", help="comma-separated row keys (default: all)")
    args = ap.parse_args(argv)
    rows = [row(k) for k in args.rows.split(",")] if args.rows else ROWS
    figs = []
    for r in rows:
        hook = fmax_writer(args.t_fault) if r.key == "fmax_hot_write" else None
        figs.append(run_row(r, args.t_fault, on_link=hook))
        f = figs[-1]
        print(f"{r.key}: observable {f['observable_s']:.2f} s, detect {f['detect_s']:.2f} s, "
              f"pos {f['pos_max_m']:.2f} m, psi {f['psi_max_deg']:.2f} deg, "
              f"pre-fault {f['pos_pre_m']:.2f} m, standby {f['standby']}, avail min {f['avail_min']:#x} "
              f"end {f['avail_end']:#x}, cmd step max {max(f['dfcmd_max_N']):.0f} N", flush=True)
    print()
    print(f"Case 2 sea, {SCENARIO}, node over the virtual wire, fault at t = {args.t_fault:g} s:")
    print(table(figs))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
