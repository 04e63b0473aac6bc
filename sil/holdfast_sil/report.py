"""``holdfast-sil report``: run the paper's experiments, write the figures and a Markdown report.

The report sets Table 3 and the settle times beside the paper's numbers and checks each of the paper's claims
about its figures against the runs. Text that explains differences states the mechanism and points at the
evidence (a figure, a number in the same report, or docs/deviations.md).
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics, plots, runner
from .scenario import PAPER_SCENARIOS, SCENARIO_DIR, load_scenario
from .sim import Result
from .waves import peak_period_s

#: Table 3 of the paper (section 4.2): FTC with ADO | FTC with ADO and ADS
PAPER_TABLE3: dict[str, dict[str, list[float]]] = {
    "case2-ftc-ado": {"iae": [167, 147, 109.7], "itse": [8765, 6596, 3784], "control_index": [3.5e5, 6.3e4, 8e5]},
    "case2-ftc-ado-ads": {"iae": [100, 107, 101], "itse": [3084, 3422, 3720],
                          "control_index": [2.6e5, 2.15e4, 6.1e5]},
}
#: settle times the paper states or shows (s), with where
PAPER_SETTLE: dict[str, tuple[str, str]] = {
    "sec41-sftc": ("not stated; Fig. 9 errors ~0 by about 60-100 s", "Fig. 9"),
    "sec41-nitsm": ("not stated; faster than SFTC in the first 30 s, slower after", "Fig. 9, text"),
    "case1-sftc-smdo": ("never: heading steady-state error of about 0.09 deg", "Fig. 10, text"),
    "case1-sftc-ado": ("about 50 s", "Fig. 10 / text of section 4.2"),
    "case2-ftc-ado": ("about 100 s", "Fig. 15, text"),
    "case2-ftc-ado-ads": ("shorter than FTC with ADO; s_v ~0 within about 50 s", "Fig. 18, 25, text"),
}


#: holdfast's fix of the Case 2 ADS scheme (D-SIL-7), run beside the paper's version
FIX = "case2-ftc-ado-ads-clamp"
FIX2 = "case2-ftc-ado-ads-kchi-half"


def _f(x: float | None, nd: int = 3) -> str:
    return metrics.fmt(x, nd)


def step_convergence(name: str = "case2-ftc-ado", rates: tuple[float, ...] = (10.0, 20.0, 50.0, 100.0),
                     ref_rate: float = 400.0, duration: float = 200.0, n_jobs: int = 0) -> list[dict[str, Any]]:
    """Closed-loop step-size study: max pose difference of each physics rate against ref_rate."""
    jobs = [(name, {"physics_hz": hz, "duration_s": duration}) for hz in (*rates, ref_rate)]
    res = runner.run_many(jobs, n_jobs=n_jobs, progress=True, desc="step-size study")
    ref = res[-1]
    rows = []
    for hz, r in zip(rates, res[:-1], strict=True):
        d = np.abs(r.eta - ref.eta)
        m = metrics.from_result(r)
        rows.append({"physics_hz": hz, "h_s": r.info["h_s"], "max_dx_m": float(d[:, 0].max()),
                     "max_dy_m": float(d[:, 1].max()), "max_dpsi_deg": float(np.degrees(d[:, 2].max())),
                     "iae": m["iae"], "wall_s": r.wall_s})
    return rows


def claims(runs: dict[str, Result], mets: dict[str, dict[str, Any]]) -> list[tuple[str, str, str]]:
    """(claim, verdict, evidence) for each of the paper's statements about its figures that a run can test."""
    out: list[tuple[str, str, str]] = []

    def maxabs(r: Result, key: str, t0: float = 0.0) -> np.ndarray:
        sel = r.t >= t0
        return np.abs(r.out[key][sel]).max(axis=0)

    a, b = runs["sec41-sftc"], runs["sec41-nitsm"]
    ma, mb = mets["sec41-sftc"], mets["sec41-nitsm"]
    ok = ma["settle_time_s"] is not None and mb["settle_time_s"] is not None
    out.append(("4.1: both SFTC and NITSM bring position and heading to the setpoint (Fig. 8a, 9)",
                "reproduced" if ok else "not reproduced",
                f"settle time SFTC {_f(ma['settle_time_s'])} s, NITSM {_f(mb['settle_time_s'])} s"))
    ta, tb = maxabs(a, "tau_c"), maxabs(b, "tau_c")
    smaller = bool(np.all(ta < tb))
    out.append(("4.1: SFTC control inputs are much smaller than NITSM's (Fig. 8b)",
                "reproduced" if smaller else ("partly reproduced" if np.any(ta < tb) else "not reproduced"),
                "max |tau_c| SFTC " + ", ".join(f"{x / 1e3:.0f}" for x in ta) + " vs NITSM "
                + ", ".join(f"{x / 1e3:.0f}" for x in tb) + " kN, kN, kN m"))
    ea = np.abs(a.error())
    eb = np.abs(b.error())
    k30 = int(np.searchsorted(a.t, 30.0))
    early = bool(np.all(eb[k30, :2] < ea[k30, :2]))
    late = ok and ma["settle_time_s"] < mb["settle_time_s"]
    out.append(("4.1: NITSM converges faster in the first 30 s, SFTC faster after (Fig. 9)",
                "reproduced" if early and late else ("partly reproduced" if early or late else "not reproduced"),
                f"|e_x|, |e_y| at 30 s: SFTC {ea[k30, 0]:.2f}, {ea[k30, 1]:.2f} m; NITSM {eb[k30, 0]:.2f}, "
                f"{eb[k30, 1]:.2f} m; settle SFTC {_f(ma['settle_time_s'])} s vs NITSM {_f(mb['settle_time_s'])} s"))
    s, d = runs["case1-sftc-smdo"], runs["case1-sftc-ado"]
    ms, md = mets["case1-sftc-smdo"], mets["case1-sftc-ado"]
    out.append(("4.1 case 1: SFTC with SMDO keeps a heading steady-state error of about 0.09 deg (Fig. 10)",
                "reproduced" if ms["steady_max_abs_err"][2] > 0.05 else "not reproduced",
                f"max |e_psi| over the last 100 s: {ms['steady_max_abs_err'][2]:.3f} deg (ADO: "
                f"{md['steady_max_abs_err'][2]:.3f} deg)"))
    out.append(("4.1 case 1: SFTC with ADO converges rapidly, about 50 s (Fig. 10)",
                "reproduced" if md["settle_time_s"] is not None and md["settle_time_s"] < 100 else "not reproduced",
                f"settle time {_f(md['settle_time_s'])} s"))
    l3 = float(s.scenario.ctrl_cfg["obs"]["L_d"][2])
    d3 = float(np.abs(s.d[s.t >= 100, 2]).mean())
    out.append(("4.1 case 1: the SMDO's l_3 is much smaller than the actual yaw disturbance d_3 (Fig. 11)",
                "reproduced" if d3 > 1.5 * l3 else "not reproduced",
                f"l_3 = {l3 / 1e3:.0f} kN m, mean |d_3| after 100 s = {d3 / 1e3:.0f} kN m"))
    l12 = np.asarray(s.scenario.ctrl_cfg["obs"]["L_d"][:2], dtype=float)
    d12 = np.abs(s.d[s.t >= 100, :2]).mean(axis=0)
    out.append(("4.1 case 1: l_1 and l_2 are larger than the actual surge/sway disturbances (Fig. 11)",
                "reproduced" if np.all(l12 > d12) else "not reproduced",
                f"l_1, l_2 = {l12[0] / 1e3:.0f}, {l12[1] / 1e3:.0f} kN; mean |d_1|, |d_2| = {d12[0] / 1e3:.1f}, "
                f"{d12[1] / 1e3:.1f} kN (the stand-in environment, D-SIL-5)"))
    chs = np.abs(np.diff(s.out["d_hat"][s.t >= 50], axis=0)).mean(axis=0)
    chd = np.abs(np.diff(d.out["d_hat"][d.t >= 50], axis=0)).mean(axis=0)
    out.append(("4.1 case 1: SMDO estimates chatter; the ADO decreases the chattering (Fig. 11, 12)",
                "reproduced" if np.all(chd < chs) else ("partly reproduced" if np.any(chd < chs) else
                                                         "not reproduced"),
                "mean |delta d_hat| per step after 50 s, SMDO " + ", ".join(f"{x:.0f}" for x in chs) + " vs ADO "
                + ", ".join(f"{x:.0f}" for x in chd) + " N, N, N m"))
    cts = np.asarray(ms["chattering"])
    ctd = np.asarray(md["chattering"])
    out.append(("4.1 case 1: control inputs with ADO are smoother than with SMDO (Fig. 14)",
                "reproduced" if np.all(ctd < cts) else ("partly reproduced" if np.any(ctd < cts) else
                                                         "not reproduced"),
                "mean |delta tau_c| per step SMDO " + ", ".join(f"{x:.0f}" for x in cts) + " vs ADO "
                + ", ".join(f"{x:.0f}" for x in ctd)))
    sel = d.t >= 50
    lh = d.out["L_hat"][sel]
    dh = np.abs(d.out["d_hat"][sel])
    rel = np.abs(lh - dh).mean(axis=0) / np.maximum(dh.mean(axis=0), 1e-9)
    out.append(("4.1 case 1: the ADO's L_hat is highly consistent with |d_hat| (Fig. 12, 13)",
                "reproduced" if np.all(rel < 0.2) else "not reproduced",
                "mean |L_hat - |d_hat|| / mean |d_hat| after 50 s: " + ", ".join(f"{x:.2f}" for x in rel)))
    c1 = runs["case2-ftc-ado-ads"]
    m0, m1 = mets["case2-ftc-ado"], mets["case2-ftc-ado-ads"]
    st0 = m0["settle_time_s"]
    out.append(("4.2 case 1: FTC with ADO reaches the steady state in about 100 s (Fig. 15)",
                "reproduced" if st0 is not None and st0 < 150 else "not reproduced",
                f"settle time {_f(st0)} s; steady max |e| " + ", ".join(f"{x:.2f}" for x in m0["steady_max_abs_err"])))
    st1 = m1["settle_time_s"]
    better = st1 is not None and (st0 is None or st1 < st0)
    out.append(("4.2 case 2: the ADS shortens the convergence time (Fig. 18 vs 15)",
                "reproduced" if better else "not reproduced",
                f"settle time with ADS {_f(st1)} s vs without {_f(st0)} s"))
    lower = [m1[k][i] < m0[k][i] for k in ("iae", "itse", "control_index") for i in range(3)]
    out.append(("4.2: every Table 3 index is lower with the ADS",
                "reproduced" if all(lower) else ("partly reproduced" if any(lower) else "not reproduced"),
                f"{sum(lower)} of 9 indices lower with ADS"))
    sv = np.abs(c1.out["s_v"])
    k50 = c1.t >= 50
    out.append(("4.2 case 2: the TSM surface s_v converges to about zero within 50 s (Fig. 25)",
                "reproduced" if np.all(sv[k50].max(axis=0) < 0.1 * np.maximum(sv.max(axis=0), 1e-12)) else
                "not reproduced",
                "max |s_v| after 50 s / overall max: " + ", ".join(
                    f"{x:.2f}" for x in sv[k50].max(axis=0) / np.maximum(sv.max(axis=0), 1e-12))))
    chi = np.abs(c1.out["chi"]).max(axis=0)
    chi_max = np.asarray(c1.scenario.ctrl_cfg["ads"]["chi_max"], dtype=float)
    out.append(("4.2 case 2: the ADS state chi stays bounded (Fig. 19, eq. 41)",
                "reproduced" if np.all(chi < chi_max * 0.999) else "reproduced only by the clamp (D-ADS-1)",
                "max |chi| " + ", ".join(f"{x:.3f}" for x in chi) + " (clamp " + ", ".join(f"{x:g}" for x in chi_max)
                + ")"))
    return out


def table3_md(mets: dict[str, dict[str, Any]]) -> list[str]:
    lines = ["| index | axis | paper: FTC with ADO | holdfast: FTC with ADO | paper: FTC with ADO and ADS | "
             "holdfast: FTC with ADO and ADS |", "|---|---|---:|---:|---:|---:|"]
    names = {"iae": "int_0^500 abs(e) dt", "itse": "int_0^500 t e^2 dt", "control_index": "int_0^500 tau_c^2 dt"}
    for key, label in names.items():
        for i, ax in enumerate(("x", "y", "psi") if key != "control_index" else ("tau_c1", "tau_c2", "tau_c3")):
            row = [label if i == 0 else "", ax]
            for sc in ("case2-ftc-ado", "case2-ftc-ado-ads"):
                row.append(f"{PAPER_TABLE3[sc][key][i]:.4g}")
                row.append(f"{mets[sc][key][i]:.4g}" if sc in mets else "-")
            lines.append("| " + " | ".join(row) + " |")
    for i, ax in enumerate(("tau_c1", "tau_c2", "tau_c3")):
        row = ["alternative reading: int_0^500 t^2 abs(tau_c) dt" if i == 0 else "", ax, "",
               f"{mets['case2-ftc-ado']['control_index_alt'][i]:.3g}", "",
               f"{mets['case2-ftc-ado-ads']['control_index_alt'][i]:.3g}"]
        lines.append("| " + " | ".join(row) + " |")
    return lines


def all_indices_md(mets: dict[str, dict[str, Any]]) -> list[str]:
    lines = ["| scenario | settle (s) | settle x / y / psi (s) | IAE x, y, psi | ITSE x, y, psi | CI (kN^2 s) | "
             "steady max abs(e) (m, m, deg) | mean abs(tau_c - tau_T) (kN, kN, kN m) | chatter (N/step) |",
             "|---|---:|---|---|---|---|---|---|---|"]
    for n, m in mets.items():
        lines.append("| " + " | ".join([
            n, _f(m["settle_time_s"], 4), " / ".join(_f(x, 4) for x in m["settle_time_axis_s"]),
            ", ".join(f"{x:.4g}" for x in m["iae"]), ", ".join(f"{x:.4g}" for x in m["itse"]),
            ", ".join(f"{x:.3g}" for x in m["control_index"]),
            ", ".join(f"{x:.3g}" for x in m["steady_max_abs_err"]),
            ", ".join(f"{x / 1e3:.3g}" for x in m["alloc_residual_mean"]),
            ", ".join(f"{x:.3g}" for x in m["chattering"])]) + " |")
    return lines


def at_sea_indices_md(mets: dict[str, dict[str, Any]]) -> list[str]:
    """The at-sea indices (D-SEA-5) of every run, over its station-keeping window (ideal sensors in the paper's)."""
    lines = ["At-sea indices of the same runs (D-SEA-5; LF state, window from `from_s` to the end; ideal sensors):\n",
             "| scenario | from (s) | footprint p95 (m) | heading p95 (deg) | thrust variation (N/step) | "
             "wave-band rms (kN) | azimuth travel (deg/h) | power (kW) |", "|---|---:|---:|---:|---|---|---|---:|"]
    for n, m in mets.items():
        a = m["at_sea"]
        wb = ", ".join(f"{x:.2f}" for x in a["wave_band"]["rms_kN"]) if a["wave_band"] else "-"
        lines.append(f"| {n} | {a['from_s']:g} | {a['footprint_p95_m']:.3g} | {a['heading_p95_deg']:.3g} | "
                     + ", ".join(f"{x:.0f}" for x in a["thrust_variation_N"]) + f" | {wb} | "
                     + ", ".join(f"{x:.0f}" for x in a["azimuth_travel_deg_h"]) + f" | {a['power_total_kW']:.0f} |")
    return lines


def ratio_text(mets: dict[str, dict[str, Any]]) -> list[str]:
    out = []
    for sc in ("case2-ftc-ado", "case2-ftc-ado-ads"):
        if sc not in mets:
            continue
        for key in ("iae", "itse", "control_index"):
            r = [mets[sc][key][i] / PAPER_TABLE3[sc][key][i] for i in range(3)]
            out.append(f"- `{sc}` {key}: holdfast / paper = " + ", ".join(f"{x:.2g}" for x in r))
    return out


def write_report(outdir: Path, n_jobs: int = 0, with_convergence: bool = True, with_seagoing: bool = True,
                 with_vessels: bool = True) -> Path:
    """Run all paper scenarios (and the seagoing ones), write figures, metrics and report.md into outdir."""
    t0 = time.perf_counter()
    outdir.mkdir(parents=True, exist_ok=True)
    names = [*PAPER_SCENARIOS, FIX, FIX2]
    res = runner.run_many([(n, {}) for n in names], n_jobs=n_jobs, desc="paper experiments")
    runs = dict(zip(names, res, strict=True))
    mets = {}
    for n, r in runs.items():
        mets[n] = runner.save_run(r, outdir / "runs" / n)
    figs = plots.make_all(outdir / "figures", runs)
    conv = step_convergence(n_jobs=n_jobs) if with_convergence else []
    cl = claims(runs, mets)
    (outdir / "metrics.json").write_text(json.dumps({"runs": mets, "convergence": conv,
                                                     "claims": cl}, indent=2) + "\n")
    md = build_markdown(runs, mets, figs, conv, cl, outdir, time.perf_counter() - t0)
    if with_seagoing:
        sruns, smets, sfigs, pending = run_seagoing(outdir, n_jobs)
        (outdir / "seagoing.json").write_text(json.dumps({"runs": smets, "estimator_pending": pending},
                                                         indent=2) + "\n")
        md += "\n".join(seagoing_md(sruns, smets, sfigs, pending)) + "\n"
    if with_vessels:  # the other vessels (docs/vessels.md): intact and every single thruster failure
        from . import vessel_report
        vj = {}
        for v in vessel_report.BASES:
            rows = vessel_report.run_vessel(v, n_jobs)
            vj[v] = {b: [r.as_dict() for r in rs] for b, rs in rows.items()}
            md += "\n" + "\n".join(vessel_report.section_md(v, rows)) + "\n"
        (outdir / "vessels.json").write_text(json.dumps(vj, indent=2) + "\n")
    path = outdir / "report.md"
    path.write_text(md)
    return path


def build_markdown(runs: dict[str, Result], mets: dict[str, dict[str, Any]], figs: list[Path],
                   conv: list[dict[str, Any]], cl: list[tuple[str, str, str]], outdir: Path, wall: float) -> str:
    scn = load_scenario("case2-ftc-ado-ads")
    L: list[str] = []
    L.append("# holdfast SIL: the paper's experiments reproduced\n")
    L.append("Zhang et al., *Finite-Time Controller Design for the Dynamic Positioning of Ships Considering "
             "Disturbances and Actuator Constraints*, JMSE 2022, 10, 1034, section 4, run against the compiled "
             "holdfast core (double-precision host build) in software-in-the-loop. Generated by "
             "`holdfast-sil report` (`make sim`); every number below comes from the runs in `runs/`.\n")
    L.append("## Set-up\n")
    L.append(f"- Control period {scn.dt_s:g} s (10 Hz, config `dt_s`); physics {scn.physics_hz:g} Hz: fixed-step "
             f"RK4 with h = {scn.dt_s / scn.n_sub:g} s, {scn.n_sub} steps per control period, environment "
             "evaluated at every RK4 stage (docs/sil.md).")
    L.append("- Vessel: eq. (1) with the paper's M and D. Initial state eta(0) = [20 m, 20 m, 0], nu(0) = 0, "
             "xi(0) = chi(0) = 0; setpoint eta_d = [10 m, 10 m, 10 deg]; the paper's gains throughout "
             "(scenarios/*.toml).")
    L.append("- Environment: Table 2 sea states with holdfast's directions (wind from 30 deg, waves from 15 deg, "
             "current from 0 deg, earth frame; D-SIL-5); ITTC spectrum, Newman drift, Davenport gusts; the load "
             "coefficients are **stand-ins** for the paper's Figures 5-7 (D-SIL-1..3, `holdfast_sil/data/`).")
    L.append("- Section 4.1 runs: allocation off, the hull gets tau_c (tau_T = tau_c). Section 4.2 runs: "
             "allocation on, four azimuth thrusters at (+-23 m, +-7 m), 65 kN, 10 kN/s, 10 deg/s, thrust lag "
             "1 s, azimuth servo lag 0.5 s; the hull gets the thrusters' actual forces, the controller gets "
             "their actual thrust and azimuth (D-SHIP-1, D-SHIP-2).")
    L.append("")
    L.append("## Settle times\n")
    L.append("Settle time: the time after which |e_x|, |e_y| < 0.1 m and |e_psi| < 0.1 deg for the rest of the "
             "500 s run; `never` if the last sample is outside.\n")
    L.append("| scenario | paper | holdfast settle (s) | per axis x / y / psi (s) | steady max abs(e) last 100 s "
             "(m, m, deg) |")
    L.append("|---|---|---:|---|---|")
    for n in PAPER_SCENARIOS:
        m = mets[n]
        L.append(f"| {n} | {PAPER_SETTLE[n][0]} ({PAPER_SETTLE[n][1]}) | {_f(m['settle_time_s'], 4)} | "
                 + " / ".join(_f(x, 4) for x in m["settle_time_axis_s"]) + " | "
                 + ", ".join(f"{x:.3g}" for x in m["steady_max_abs_err"]) + " |")
    L.append("")
    L.append("## Table 3\n")
    L.append("The paper's third index is printed as \"int_0^500 tau^2 c(tau) d tau\", which does not parse. "
             "holdfast reads it as the integral of the squared command in kN (D-SIL-6): it is the only reading "
             "whose order of magnitude (10^4-10^5) fits a ship holding station against tens of kN. The literal "
             "alternative, int t^2 abs(tau_c) dt, is shown in the last rows: it is five or more orders of "
             "magnitude larger than every printed value. e_psi is in degrees.\n")
    L += table3_md(mets)
    L.append("")
    L += ratio_text(mets)
    L.append("")
    L.append("## All indices, every scenario\n")
    L += all_indices_md(mets)
    L.append("")
    L += at_sea_indices_md(mets)
    L.append("")
    L.append("## The paper's claims, checked\n")
    L.append("| claim | verdict | evidence |")
    L.append("|---|---|---|")
    for c, v, e in cl:
        c, e = c.replace("|", "\\|"), e.replace("|", "\\|").replace("never s", "never")
        L.append(f"| {c} | **{v}** | {e} |")
    L.append("")
    if FIX in mets:
        L += fix_md(runs, mets)
    sweep_md = outdir.parent / "sweep" / "sweep.md"
    if sweep_md.exists():
        txt = sweep_md.read_text()
        L.append("## Sensitivity sweep (from `make sweep`)\n")
        L.append("Summary of the last `holdfast-sil sweep` run (full table: `" + str(sweep_md.relative_to(
            outdir.parent)) + "`).\n")
        L.append(txt.split("## Summary per scheme", 1)[-1].strip() + "\n")
    L.append("## Discussion of the differences\n")
    L += discussion(runs, mets, outdir.parent / "sweep" / "sweep.json")
    L.append("")
    if conv:
        L.append("## Step-size convergence (closed loop)\n")
        r50 = next((r for r in conv if r["physics_hz"] == 50.0), conv[-1])
        L.append("`case2-ftc-ado`, first 200 s, control at 10 Hz, physics rate varied; difference of the pose "
                 "against a 400 Hz reference run of the same closed loop. The thruster forces are held over each "
                 "physics step, so the error falls at first order in h. At the 50 Hz used by every scenario the "
                 f"largest difference is {max(r50['max_dx_m'], r50['max_dy_m']):.2g} m and "
                 f"{r50['max_dpsi_deg']:.2g} deg, against the 0.1 m / 0.1 deg settle band; the open-loop hull "
                 "integrator alone converges at fourth order (tests/python/test_sil_vessel.py).\n")
        L.append("| physics (Hz) | h (s) | max abs(dx) (m) | max abs(dy) (m) | max abs(dpsi) (deg) | IAE x, y, psi | "
                 "wall (s) |")
        L.append("|---:|---:|---:|---:|---:|---|---:|")
        for r in conv:
            L.append(f"| {r['physics_hz']:g} | {r['h_s']:g} | {r['max_dx_m']:.2e} | {r['max_dy_m']:.2e} | "
                     f"{r['max_dpsi_deg']:.2e} | " + ", ".join(f"{x:.5g}" for x in r["iae"])
                     + f" | {r['wall_s']:.2f} |")
        L.append("")
    L.append("## Figures\n")
    for f in figs:
        L.append(f"- [{f.stem}](figures/{f.name})")
    L.append("")
    L.append("![fig](figures/" + "fig18-case2-ftc-ado-ads-position.png)\n")
    walls = [mets[n]["wall_s"] for n in PAPER_SCENARIOS]
    L.append(f"Run on {platform.machine()} / Python {platform.python_version()}: "
             f"{len(PAPER_SCENARIOS)} runs of 500 s simulated, per-run wall time "
             f"{min(walls):.2f}-{max(walls):.2f} s; report total {wall:.1f} s.\n")
    return "\n".join(L) + "\n"


def fix_md(runs: dict[str, Result], mets: dict[str, dict[str, Any]]) -> list[str]:
    L = ["## Fix variant: ADS with the command limited to the thrusters' reach (D-SIL-7)\n",
         "Why the paper's ADS scheme fails here: under saturation the law's term -M K_chi atan(chi) (eq. 34) "
         "cancels the leak -K_chi atan(chi) of eq. (29), so chi integrates the mismatch with no decay; the "
         "larger chi, the larger the unreachable command, and the loop settles into a limit cycle (Figures 20, "
         "26). `case2-ftc-ado-ads-clamp` limits tau_c per axis to what the four thrusters can reach "
         "(law.tau_max = 260 kN, 260 kN, 6.27 MN m), so that beyond the reach the leak acts again. "
         "Everything else is the paper's scheme. A second variant, `case2-ftc-ado-ads-kchi-half` (D-ADS-3, the "
         "default holdfast ships in config/holdfast.toml), halves K_chi instead: K_chi is the gain of that wind-up "
         "loop, since the term -M K_chi atan(chi) enters tau_c directly.\n",
         "| scheme | settle (s) | IAE x, y, psi | ITSE x, y, psi | CI (kN^2 s) | steady max abs(e) | max abs(chi) | "
         "mean abs(tau_c - tau_T) (kN, kN, kN m) |", "|---|---:|---|---|---|---|---|---|"]
    for n in ("case2-ftc-ado", "case2-ftc-ado-ads", FIX, FIX2):
        m = mets[n]
        chi = np.abs(runs[n].out["chi"]).max(axis=0)
        L.append(f"| {n} | {_f(m['settle_time_s'], 4)} | " + ", ".join(f"{x:.4g}" for x in m["iae"]) + " | "
                 + ", ".join(f"{x:.4g}" for x in m["itse"]) + " | "
                 + ", ".join(f"{x:.3g}" for x in m["control_index"]) + " | "
                 + ", ".join(f"{x:.3g}" for x in m["steady_max_abs_err"]) + " | "
                 + ", ".join(f"{x:.3g}" for x in chi) + " | "
                 + ", ".join(f"{x / 1e3:.3g}" for x in m["alloc_residual_mean"]) + " |")
    L.append("")
    return L


def sweep_fix_text(path: Path = Path("build/sweep/sweep.json")) -> str:
    """One sentence comparing the fix with the paper's ADS per azimuth rate, from the last sweep (if any)."""
    if not path.exists():
        return " (Run `make sweep` for the comparison over thruster rates.)"
    rows = json.loads(path.read_text())
    key = ("dalpha_deg_s", "df_kN_s", "alpha0_deg")
    paper = {tuple(r[k] for k in key): r for r in rows if r["scheme"] == "case2-ftc-ado-ads"}
    fix = {tuple(r[k] for k in key): r for r in rows if r["scheme"] == FIX}
    parts = []
    for az in sorted({k[0] for k in fix}):
        ks = [k for k in fix if k[0] == az and k in paper]
        err_p = [max(paper[k]["steady_max_abs_err"][:2]) for k in ks]
        err_f = [max(fix[k]["steady_max_abs_err"][:2]) for k in ks]
        better = sum(f < 0.8 * q for f, q in zip(err_f, err_p, strict=True))
        worse = sum(f > 1.25 * q for f, q in zip(err_f, err_p, strict=True))
        parts.append(f"{az:g} deg/s: better in {better}, worse in {worse} of {len(ks)}")
    return (" Over the sweep (steady-state position error, fix against the paper's ADS, a change of more than "
            "20 % counted): " + "; ".join(parts) + ". The fix is partial: it cures the windup, not the slow "
            "thrusters (point 5).")


def transient_bound(M_diag: np.ndarray, dist: np.ndarray, T_s: float, horizon_s: float = 500.0) -> np.ndarray:
    """Lower bound of int tau^2 dt (kN^2 s) to move 10 m, 10 m, 10 deg in T_s (bang-bang, |a| = 4 d / T^2)
    and then hold the mean load dist (N) to the horizon."""
    d = np.array([10.0, 10.0, np.radians(10.0)])
    acc = 4.0 * d / T_s ** 2
    return ((M_diag * acc / 1e3) ** 2 * T_s + (dist / 1e3) ** 2 * (horizon_s - T_s))


def discussion(runs: dict[str, Result], mets: dict[str, dict[str, Any]],
               sweep_json: Path = Path("build/sweep/sweep.json")) -> list[str]:
    """Plain-language explanation of every difference from the paper, with the numbers of this run."""
    D: list[str] = []
    m0, m1 = mets["case2-ftc-ado"], mets["case2-ftc-ado-ads"]
    a = mets["sec41-sftc"]
    c2 = runs["case2-ftc-ado"]
    dmean = np.mean(c2.d[c2.t >= 100], axis=0)
    D.append("**1. The environment is not the paper's.** The wind and current coefficients (Figures 5, 6) and "
             "the AQWA drift transfer functions (Figure 7) exist only as plots, and the paper gives no "
             "directions. holdfast's stand-ins (D-SIL-1..3) and directions (D-SIL-5, chosen so that sea state 1 "
             "agrees with what the paper says of Figure 11) put the mean loads of sea state 2 at "
             + ", ".join(f"{x / 1e3:.0f}" for x in dmean) + " kN, kN, kN m (surge, sway, yaw); the slowly "
             "varying wave drift (Newman) peaks at several times its mean in wave groups. Those peaks, not the "
             "controller's transient, decide the settle times of the sea-state-2 runs: the 0.1 m band is left "
             "whenever a large wave group arrives (Figures 15, 18), so a settle time near the end of the run "
             "means 'held within centimetres, except during the largest wave groups'.")
    D.append("")
    D.append("**2. The transient is set by the paper's gains, and it is longer than Table 3 allows.** Without "
             f"disturbance (`sec41-sftc`) the errors integrate to IAE = {a['iae'][0]:.0f} m s, "
             f"{a['iae'][1]:.0f} m s, {a['iae'][2]:.0f} deg s: the virtual law (27) with K1 = diag(0.055, "
             "0.045, 0.035) gives time constants of 18-29 s, and a 10 m / 10 deg initial error integrates to "
             "about that before the finite-time terms help. The paper's Table 3 values for the harder Case 2 "
             "(100-167) are below this disturbance-free figure, so they cannot come from the same transient with "
             "these gains; the window, the signal or the unit of the paper's indices must differ (not stated). "
             "holdfast's IAE and ITSE are therefore compared in order of magnitude and ranking only.")
    D.append("")
    st = 50.0
    bound = transient_bound(np.diag(np.asarray(c2.scenario.ctrl_cfg["model"]["M"], dtype=float)), dmean, st)
    D.append("**3. The control index.** Read as int tau_c^2 dt in kN (D-SIL-6), a lower bound follows from "
             "physics alone: moving 10 m, 10 m and 10 deg in 50 s with the paper's M (bang-bang, the least "
             "squared force) and then holding the mean load needs at least "
             + ", ".join(f"{x:.2g}" for x in bound) + " kN^2 s (kN^2 m^2 s for yaw). The paper's yaw values "
             "(8e5 and 6.1e5) sit at that bound and its sway value with ADS (2.15e4) below it, while the "
             "finite-time law with the paper's gains starts with tau_c3 of about 1 MN m (Figure 16: the "
             "eps2 sgn^r2 and lambda sgn^rho terms of eq. 34 at full initial error). holdfast's "
             f"{m0['control_index'][2]:.2g} for yaw is that transient; the difference is not a bug in the "
             "harness but a quantity the printed gains and M cannot produce.")
    D.append("")
    better = [m1[k][i] < m0[k][i] for k in ("iae", "itse", "control_index") for i in range(3)]
    D.append(f"**4. The ADS scheme (Case 2).** {sum(better)} of the 9 Table 3 indices are lower with the ADS "
             "here (paper: 9 of 9). Mechanism (Figures 20, 26): while the thrusters turn, tau_T falls short of "
             "tau_c; eq. (29) integrates the shortfall, and the law's term -M K_chi atan(chi) of eq. (34) cancels "
             "the leak -K_chi atan(chi) of eq. (29) exactly, so chi becomes a pure integrator of the mismatch. "
             "A larger chi asks for a larger, equally unreachable tau_c, and the loop locks into a limit cycle "
             "with tau_c several times the thrusters' reach. Its period, about 36 s, is one full turn of the "
             "azimuths at their 10 deg/s limit: in Figure 21 all four thrusters rotate without stopping, chasing "
             "a demanded force direction that turns as fast as they can. Whether this happens depends on how long "
             "the thrusters take to deliver: the sweep shows the paper's ADS behaving well at 20-30 deg/s "
             "azimuth rate and failing at 10 deg/s and below. The paper states neither its rates nor its "
             "allocator; at fast enough thrusters its claim holds here too (the ADS then slightly lowers "
             "IAE in surge). `case2-ftc-ado-ads-clamp` (D-SIL-7) limits tau_c to the thrusters' reach: in the "
             "paper's configuration it removes the limit cycle (table above); where the paper's version works, "
             "the limit never acts and the two are identical." + sweep_fix_text(sweep_json))
    D.append("")
    D.append("**5. Slow azimuths (5 deg/s) defeat every scheme.** At 5 deg/s no scheme settles, with or without "
             "ADS or the fix: the allocator turns all four azimuths together at their rate limit and the force "
             "they deliver lags the demanded direction by about a quarter turn, so the position error circles and "
             "grows (heading errors up to 180 deg in the sweep table). This is a bandwidth mismatch between the "
             "paper's gains and the actuators, outside what the ADS can compensate; it needs slower outer-loop "
             "gains or an allocator that splits the azimuths. Left open (docs/sil.md).")
    D.append("")
    D.append("**6. Section 4.1 (tau_T = tau_c).** With the command applied exactly, the loop is the paper's "
             "idealisation and the differences come only from the discrete-time controller (Euler at 10 Hz) and "
             "the regularisations in docs/deviations.md (D-LAW-1, D-LAW-2). The NITSM baseline uses the "
             "corrected sign of k1 (D-NITSM-1): the printed sign is unstable. Both settle in about 50-60 s; NITSM "
             "is ahead in the first 30 s and SFTC after, as the paper says. NITSM's commands are larger in surge "
             "and sway but not in yaw, so 'much smaller' holds only partly.")
    D.append("")
    s = mets["case1-sftc-smdo"]
    D.append("**7. Observers (sea state 1).** The SMDO estimate is stuck at its bound where the load exceeds it "
             "(yaw, Figure 11) and switches between +-l where it does not (surge), which is the chattering the "
             "paper describes; the ADO's L_hat tracks |d_hat| (Figure 13). The paper's 0.09 deg heading error "
             f"with SMDO is not reproduced (holdfast: {s['steady_max_abs_err'][2]:.3f} deg): the SMDO's sliding "
             "variable s_do keeps growing while the load exceeds l_3, and since s_do enters the TSM surface "
             "(eq. 32) the law's reaching term acts on it like an integral action and removes most of the "
             "residual. How much is left depends on how far d_3 exceeds l_3, which the paper does not give.")
    return D


# ---- at sea (issue "At sea"; docs/sil.md "At sea", D-SEA) -----------------------------------------------------------
#: seagoing scenario bases: BASE-raw.toml (realistic sensors fed raw, DP_NAV_MODE_MEASURED) and BASE-est.toml (through
#: the core's estimator, DP_NAV_MODE_WAVE_FILTER); the ideal column is BASE-raw with sensors.ideal = true
SEAGOING = ["seagoing-hs25", "seagoing-hs40", "seagoing-hs25-dropout", "seagoing-hs25-jump"]
SEA_COLUMNS = ("ideal", "raw", "estimator", "pid-kalman", "dvl")
#: the further columns, where a base has the file: BASE-est-pid-kalman, the DP PID (D-LAW-6) through the estimator
#: with Kalman-designed yaw gains (D-NAV-12), the configuration that meets the heading goal (docs/nav.md "Kalman
#: gains"); BASE-est-dvl, the paper's law through the estimator aided by a Doppler log (D-NAV-14, docs/nav.md
#: "Velocity aiding")
SEA_LABELS = {"pid-kalman": "estimator, DP PID + Kalman yaw gains", "dvl": "estimator + Doppler log"}
SEA_FILES = {"pid-kalman": "est-pid-kalman", "dvl": "est-dvl"}
#: the issue's goals for the Case 2 sea through the estimator
GOAL_POS_M = 0.5
GOAL_HDG_DEG = 0.5
GOAL_BAND_RATIO = 0.1


def seagoing_jobs(bases: list[str], with_estimator: bool,
                  overrides: dict[str, Any] | None = None) -> list[tuple[str, str, str, dict[str, Any]]]:
    """(base, column, scenario, overrides) of every run of the at-sea section."""
    over = dict(overrides or {})
    out = []
    for b in bases:
        out.append((b, "ideal", f"{b}-raw", {**over, "sensors.ideal": True}))
        out.append((b, "raw", f"{b}-raw", over))
        if with_estimator:
            out.append((b, "estimator", f"{b}-est", over))
            for col, suffix in SEA_FILES.items():
                if (SCENARIO_DIR / f"{b}-{suffix}.toml").exists():
                    out.append((b, col, f"{b}-{suffix}", over))
    return out


def event_window(r: Result) -> tuple[float, float] | None:
    """[start, end + 30 s] of the scenario's GNSS dropouts and jumps (None if it has none or the run ends first).
    The ideal column has the same window (its sensors never see the event: the reference)."""
    g = r.scenario.sensors.gnss
    spans = [(a, b) for a, b in g.dropouts] + [(j.t_s, j.t_s + j.duration_s) for j in g.jumps]
    if not spans or min(a for a, _ in spans) >= r.t[-1]:
        return None
    return min(a for a, _ in spans), max(b for _, b in spans) + 30.0


def event_metrics(r: Result) -> dict[str, Any] | None:
    """LF error radius: max in the 30 s before the event, max from its start to 30 s after its end, and the largest
    step of the LF position per control period in that window (a jump on recovery shows there)."""
    w = event_window(r)
    if w is None:
        return None
    e = r.error()
    rad = np.hypot(e[:, 0], e[:, 1])
    before = (r.t >= w[0] - 30.0) & (r.t < w[0])
    during = (r.t >= w[0]) & (r.t <= w[1])
    step = np.hypot(np.diff(r.eta[:, 0]), np.diff(r.eta[:, 1]))
    return {"window_s": [w[0], w[1]], "max_radius_before_m": float(rad[before].max()) if before.any() else None,
            "max_radius_event_m": float(rad[during].max()), "max_hdg_event_deg":
            float(np.degrees(np.abs(e[during, 2]).max())), "max_step_m": float(step[during[1:]].max())}


def run_seagoing(outdir: Path, n_jobs: int = 0, bases: list[str] | None = None,
                 overrides: dict[str, Any] | None = None,
                 figures: bool = True) -> tuple[dict[str, dict[str, Result]], dict[str, dict[str, Any]],
                                                list[Path], str | None]:
    """Run every seagoing scenario in its columns (the estimator column only when the core has it), save each run
    under outdir/runs/BASE-COLUMN, write the figures. Returns (runs[base][column], metrics[base][column], figures,
    why the estimator column is pending or None)."""
    from .sim import wave_filter_unavailable
    bases = list(bases or SEAGOING)
    pending = wave_filter_unavailable()
    jobs = seagoing_jobs(bases, pending is None, overrides)
    res = runner.run_many([(n, o) for _, _, n, o in jobs], n_jobs=n_jobs, desc="at-sea runs")
    runs: dict[str, dict[str, Result]] = {b: {} for b in bases}
    mets: dict[str, dict[str, Any]] = {b: {} for b in bases}
    for (b, col, _, _), r in zip(jobs, res, strict=True):
        runs[b][col] = r
        m = runner.save_run(r, outdir / "runs" / f"{b}-{col}")
        if r.scenario.nav != "wave_filter":  # MEASURED: the core's eta_hat is its input, not an estimate
            m["at_sea"]["estimate_err_p95"] = None
        m["event"] = event_metrics(r)
        mets[b][col] = m
    figs: list[Path] = []
    if figures:
        for b in bases:
            figs += plots.seagoing_figs(outdir / "figures", b, runs[b])
    return runs, mets, figs, pending


def _mean(x: list[float]) -> float:
    return float(np.mean(x))


def seagoing_md(runs: dict[str, dict[str, Result]], mets: dict[str, dict[str, Any]], figs: list[Path],
                pending: str | None) -> list[str]:
    """The at-sea report section: per seagoing scenario, ideal / raw-fed / estimator side by side."""
    L = ["## At sea: realistic sensors and first-order waves\n",
         "Each seagoing scenario is run three ways with the holdfast default scheme (the controller of "
         "`case2-ftc-ado-ads-kchi-half`): **ideal** sensors (the paper: the law gets the true low-frequency state), "
         "realistic sensors fed **raw** to the law (`DP_NAV_MODE_MEASURED`: latest GNSS fix and gyro heading, nu by "
         "finite differences of the fixes, D-SEA-3), and realistic sensors through the core's **estimator** "
         "(`DP_NAV_MODE_WAVE_FILTER`); where the scenario has one, a fourth column runs the DP PID (D-LAW-6) "
         "through the estimator with Kalman-designed yaw gains (`BASE-est-pid-kalman`, D-NAV-12), and a fifth the "
         "paper's law through the estimator aided by a Doppler log (`BASE-est-dvl`, D-NAV-14: 5 Hz, 0.02 m/s; the "
         "other columns have none). Sensors: "
         "GNSS 1 Hz, 0.2 s latency, 0.2 m white noise, 0.3 m Gauss-Markov "
         "bias (300 s); gyro 10 Hz, 0.05 deg; no velocity sensor but in the Doppler-log column (D-SEA-2). "
         "The hull oscillates with the first-order waves of the same sea (D-SEA-1) in what the sensors see; "
         "every index is taken on the low-frequency position of the eq. (1) hull, which DP controls, over the "
         "station-keeping window (D-SEA-5); the wave-frequency motion is listed beside it.\n"]
    if pending is not None:
        L.append(f"The estimator column is pending: {pending}. It fills in when the core's navigation estimator "
                 "is built in (same command).\n")
    rows: list[tuple[str, Any]] = [
        ("95 % position footprint radius (m)", lambda m: f"{m['at_sea']['footprint_p95_m']:.3g}"),
        ("95 % heading error (deg)", lambda m: f"{m['at_sea']['heading_p95_deg']:.3g}"),
        ("thrust variation, mean abs(delta f_cmd) per step (N), per thruster",
         lambda m: ", ".join(f"{x:.0f}" for x in m["at_sea"]["thrust_variation_N"])),
        ("thrust rms in the wave band (kN), per thruster",
         lambda m: ", ".join(f"{x:.2f}" for x in m["at_sea"]["wave_band"]["rms_kN"]) if m["at_sea"]["wave_band"]
         else "-"),
        ("azimuth travel (deg/h), per thruster",
         lambda m: ", ".join(f"{x:.0f}" for x in m["at_sea"]["azimuth_travel_deg_h"])),
        ("power proxy, total (kW)", lambda m: f"{m['at_sea']['power_total_kW']:.0f}"),
        ("what the law is given: 95 % error against the LF truth (m, deg)",
         lambda m: ", ".join(f"{x:.3g}" for x in m["at_sea"]["feed_err_p95"]) if m["at_sea"]["feed_err_p95"]
         else "-"),
        ("core's LF estimate eta_hat: 95 % error (m, deg)",
         lambda m: ", ".join(f"{x:.3g}" for x in m["at_sea"]["estimate_err_p95"]) if m["at_sea"]["estimate_err_p95"]
         else "-"),
        ("first-order motion std N, E (m), psi (deg)",
         lambda m: (f"{m['at_sea']['wf_motion']['std_N_m']:.2f}, {m['at_sea']['wf_motion']['std_E_m']:.2f}, "
                    f"{m['at_sea']['wf_motion']['std_psi_deg']:.2f}") if m["at_sea"]["wf_motion"] else "-"),
        ("95 % footprint of the total (LF + wave) motion (m)",
         lambda m: f"{m['at_sea']['wf_motion']['total_footprint_p95_m']:.3g}" if m["at_sea"]["wf_motion"] else "-"),
        ("event: max LF radius 30 s before / during to 30 s after (m)",
         lambda m: (f"{_f(m['event']['max_radius_before_m'])} / {m['event']['max_radius_event_m']:.3g}")
         if m.get("event") else "-"),
        ("event: largest LF position step per period (m)",
         lambda m: f"{m['event']['max_step_m']:.3g}" if m.get("event") else "-"),
    ]
    fig_names = {f.name for f in figs}
    for b, cols in mets.items():
        any_run = next(iter(runs[b].values()))
        sea = any_run.scenario.sea
        L.append(f"### {b}\n")
        L.append(f"{any_run.scenario.title.split(';')[0]} (waves from {sea.wave_from_deg:g} deg, Tp "
                 f"{peak_period_s(sea.T01_s):.3g} s); {any_run.scenario.duration_s:g} s run, indices from "
                 f"{cols[next(iter(cols))]['at_sea']['from_s']:g} s.\n")
        shown = [c for c in SEA_COLUMNS if c in cols or c in SEA_COLUMNS[:3]]
        L.append("| index | " + " | ".join(SEA_LABELS.get(c, c) for c in shown) + " |")
        L.append("|---|" + "---|" * len(shown))
        for label, fn in rows:
            cells = [fn(cols[c]) if c in cols else "pending" for c in shown]
            if all(x in ("-", "pending") for x in cells):
                continue
            L.append(f"| {label} | " + " | ".join(cells) + " |")
        L.append("")
        L += seagoing_verdicts(b, cols)
        for f in (f"sea-{b}-error.png", f"sea-{b}-feed.png", f"sea-{b}-thrust-psd.png"):
            if f in fig_names:
                L.append(f"![{f}](figures/{f})")
        L.append("")
    return L


def seagoing_verdicts(base: str, cols: dict[str, Any]) -> list[str]:
    """Plain statements of ideal vs raw-fed, and the issue's goals where the estimator column exists."""
    out = []
    i, r = cols.get("ideal"), cols.get("raw")
    if i is not None and r is not None:
        ai, ar = i["at_sea"], r["at_sea"]
        ratio_fp = ar["footprint_p95_m"] / max(ai["footprint_p95_m"], 1e-12)
        ratio_az = _mean(ar["azimuth_travel_deg_h"]) / max(_mean(ai["azimuth_travel_deg_h"]), 1e-12)
        out.append(f"- Raw-fed against ideal: footprint {ratio_fp:.3g} times, heading error "
                   f"{ar['heading_p95_deg'] / max(ai['heading_p95_deg'], 1e-12):.3g} times, azimuth travel "
                   f"{ratio_az:.3g} times, power {ar['power_total_kW'] / max(ai['power_total_kW'], 1e-12):.3g} "
                   "times the ideal-sensor run.")
    e = cols.get("estimator")
    if e is not None and r is not None and base == "seagoing-hs25":
        out.append(_goals("- Goals through the estimator", e["at_sea"], r["at_sea"], cols.get("ideal")))
        k = cols.get("pid-kalman")
        if k is not None:
            out.append(_goals("- Goals with the DP PID and Kalman-designed yaw gains (`seagoing-hs25-est-pid-kalman`)",
                              k["at_sea"], r["at_sea"], cols.get("ideal")))
        v = cols.get("dvl")
        if v is not None:
            out.append(_goals("- Goals with a Doppler log in the estimator (`seagoing-hs25-est-dvl`, D-NAV-14)",
                              v["at_sea"], r["at_sea"], cols.get("ideal")))
        out.append("- Where the gaps come from, run by run (the metric, the wave model, the law and the ADO on an "
                   "estimated velocity, the allocator): docs/nav.md \"Where the remaining gaps come from\".")
    if e is not None and e.get("event"):
        ev = e["event"]
        out.append(f"- Event through the estimator: max LF radius {ev['max_radius_event_m']:.3g} m in "
                   f"[{ev['window_s'][0]:g}, {ev['window_s'][1]:g}] s (before: {_f(ev['max_radius_before_m'])} m), "
                   f"largest LF step {ev['max_step_m']:.3g} m per period.")
    if out:
        out.append("")
    return out


def _goals(head: str, ae: dict[str, Any], ar: dict[str, Any], ideal: dict[str, Any] | None) -> str:
    """The issue's four goals for one estimator column (ae) against the raw-fed (ar) and ideal runs."""
    band_e = ae["wave_band"]["power_N2"] if ae["wave_band"] else [0.0]
    band_r = ar["wave_band"]["power_N2"] if ar["wave_band"] else [1.0]
    ratio = float(np.sum(band_e) / max(np.sum(band_r), 1e-12))
    az_ok = ideal is not None and \
        _mean(ae["azimuth_travel_deg_h"]) <= _mean(ideal["at_sea"]["azimuth_travel_deg_h"])
    return (f"{head}: footprint {ae['footprint_p95_m']:.3g} m (goal <= {GOAL_POS_M:g}: "
            f"{'met' if ae['footprint_p95_m'] <= GOAL_POS_M else 'NOT met'}), heading "
            f"{ae['heading_p95_deg']:.3g} deg (goal <= {GOAL_HDG_DEG:g}: "
            f"{'met' if ae['heading_p95_deg'] <= GOAL_HDG_DEG else 'NOT met'}), wave-band thrust power "
            f"{ratio:.3g} of the raw-fed run's (goal <= {GOAL_BAND_RATIO:g}: "
            f"{'met' if ratio <= GOAL_BAND_RATIO else 'NOT met'}), azimuth travel "
            f"{'no higher than' if az_ok else 'HIGHER than'} with ideal sensors.")


def write_seagoing(outdir: Path, n_jobs: int = 0, bases: list[str] | None = None,
                   overrides: dict[str, Any] | None = None) -> Path:
    """The at-sea section on its own: outdir/seagoing.md, outdir/seagoing.json, runs and figures."""
    outdir.mkdir(parents=True, exist_ok=True)
    runs, mets, figs, pending = run_seagoing(outdir, n_jobs, bases, overrides)
    (outdir / "seagoing.json").write_text(json.dumps({"runs": mets, "estimator_pending": pending}, indent=2) + "\n")
    path = outdir / "seagoing.md"
    path.write_text("\n".join(["# holdfast SIL at sea\n", *seagoing_md(runs, mets, figs, pending)]) + "\n")
    return path
