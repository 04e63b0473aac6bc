"""A vessel's report section: its scenarios intact and with every single thruster failure (docs/vessels.md).

For each base scenario of a vessel the runs are: intact, then thruster i failed (``fail_zero``, reported by its
drive, at ``t_fail_s``) for every i. The figures per run, over t >= t_fail_s (the whole run for the intact row's
own window): the largest LF position and heading error, the error at the end, the 95th-percentile footprint of the
last half of the post-failure window, the largest thrust utilisation |f| / limit, and the power proxy (in the
JSON only: metrics.py's proxy is calibrated on the paper ship's 65 kN thrusters and overstates larger ones). The worst
failure is the DP2 case; the verdict uses the DP2 promise of the fault issue (position within 2 m, heading within
3 deg).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics, runner
from .scenario import load_scenario
from .sim import Result

#: the DP2 promise (docs/node.md, the fault campaign): position and heading held within these after one failure
DP2_POS_M = 2.0
DP2_HDG_DEG = 3.0
#: a vessel's report scenarios (base names); a base may already hold a fault: only its intact form is used here
BASES = {"supply76": ["supply76-case2", "supply76-beam", "supply76-beam-headed"]}


@dataclass
class Row:
    base: str
    failed: int | None           # thruster index (0-based), None: intact
    max_pos_m: float
    max_hdg_deg: float
    end_pos_m: float
    footprint_p95_m: float
    util_max: float
    power_kW: float
    finite: bool

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def jobs(base: str, t_fail_s: float = 300.0) -> list[tuple[str, dict[str, Any]]]:
    """(scenario, overrides): intact, then each single thruster failure at t_fail_s."""
    scn = load_scenario(base)
    dur = {"duration_s": max(scn.duration_s, t_fail_s + 400.0)}
    out: list[tuple[str, dict[str, Any]]] = [(base, {**dur, "thrusters.faults": []})]
    for i in range(len(scn.specs)):
        out.append((base, {**dur, "thrusters.faults": [{"thruster": i, "kind": "fail_zero", "t_s": t_fail_s,
                                                         "report": True, "detect_s": 0.0}]}))
    return out


def row_of(base: str, failed: int | None, r: Result, t_fail_s: float) -> Row:
    t = r.t
    e = r.error()
    sel = t >= t_fail_s - 1e-9
    pos = np.hypot(e[sel, 0], e[sel, 1])
    hdg = np.degrees(np.abs(e[sel, 2]))
    t_half = t_fail_s + 0.5 * (t[-1] - t_fail_s)
    fp = metrics.at_sea(t, e, r.out["f_cmd_N"], r.f_act, r.alpha_act, t_half)
    lim = np.array([max(s.f_max_N, -s.f_min_N) for s in r.scenario.specs])
    util = float(np.max(np.abs(r.f_act[sel]) / lim[None, :]))
    return Row(base=base, failed=failed, max_pos_m=float(pos.max()), max_hdg_deg=float(hdg.max()),
               end_pos_m=float(pos[-1]), footprint_p95_m=float(fp["footprint_p95_m"]), util_max=util,
               power_kW=float(fp["power_total_kW"]),
               finite=bool(np.all(np.isfinite(r.eta)) and np.all(np.isfinite(r.out["tau_c"]))))


def run_vessel(vessel: str, n_jobs: int = 0, t_fail_s: float = 300.0,
               bases: list[str] | None = None) -> dict[str, list[Row]]:
    """Every base scenario of the vessel, intact and with each single failure. Returns rows per base."""
    out: dict[str, list[Row]] = {}
    for base in bases or BASES[vessel]:
        js = jobs(base, t_fail_s)
        res = runner.run_many(js, n_jobs=n_jobs, desc=f"{base}: intact + single failures")
        out[base] = [row_of(base, None if i == 0 else i - 1, r, t_fail_s) for i, r in enumerate(res)]
    return out


def worst(rows: list[Row]) -> Row:
    """The worst single failure: the largest position error after the failure (heading breaks ties)."""
    fails = [r for r in rows if r.failed is not None]
    return max(fails, key=lambda r: (r.max_pos_m, r.max_hdg_deg))


def section_md(vessel: str, rows: dict[str, list[Row]], t_fail_s: float = 300.0) -> list[str]:
    from .vessels import load_info
    info = load_info(vessel)
    L = [f"## Second vessel: {info.title}\n",
         f"Vessel file `{info.config_path.relative_to(info.config_path.parents[2]).as_posix()}` "
         "(docs/vessels.md). Each base scenario is run intact and with every single thruster failure (fail_zero, "
         f"reported by the drive, at {t_fail_s:g} s). Errors are of the LF position over t >= {t_fail_s:g} s; the "
         "footprint p95 is over the last half of that window; utilisation is the largest |f| / limit; power by "
         f"the project's one proxy (metrics.py). DP2 promise: position within {DP2_POS_M:g} m, heading within "
         f"{DP2_HDG_DEG:g} deg.\n"]
    for base, rs in rows.items():
        scn = load_scenario(base)
        L.append(f"### {base}: {scn.title}\n")
        L.append("| case | max pos err (m) | max heading err (deg) | pos err at end (m) | footprint p95 (m) "
                 "| max utilisation |")
        L.append("|---|---:|---:|---:|---:|---:|")
        w = worst(rs)
        for r in rs:
            name = "intact" if r.failed is None else f"thruster {r.failed + 1} failed"
            if r is w:
                name += " (worst: DP2 case)"
            L.append(f"| {name} | {r.max_pos_m:.3f} | {r.max_hdg_deg:.3f} | {r.end_pos_m:.3f} | "
                     f"{r.footprint_p95_m:.3f} | {r.util_max:.2f} |")
        ok = w.max_pos_m <= DP2_POS_M and w.max_hdg_deg <= DP2_HDG_DEG and all(r.finite for r in rs)
        L.append("")
        L.append(f"Worst single failure: thruster {w.failed + 1 if w.failed is not None else '-'}, "
                 f"{w.max_pos_m:.2f} m / {w.max_hdg_deg:.2f} deg: "
                 + ("**holds the DP2 promise**." if ok else "**outside the DP2 promise** (the vessel keeps station "
                    "but its excursion exceeds it; docs/vessels.md)."))
        L.append("")
    return L


def write_vessel(vessel: str, outdir: Path, n_jobs: int = 0) -> Path:
    """outdir/vessel.md and outdir/vessel.json for one vessel."""
    outdir.mkdir(parents=True, exist_ok=True)
    rows = run_vessel(vessel, n_jobs)
    (outdir / "vessel.json").write_text(json.dumps({b: [r.as_dict() for r in rs] for b, rs in rows.items()},
                                                   indent=2) + "\n")
    path = outdir / "vessel.md"
    path.write_text("\n".join(["# holdfast SIL: " + vessel + "\n", *section_md(vessel, rows)]) + "\n")
    return path
