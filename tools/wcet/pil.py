#!/usr/bin/env python3
"""``make pil``: the paper's Case 2 and the default scheme under processor-in-the-loop, compared with the in-process
float build of the same node, plus the board image's per-tick cost, stack and memory (docs/pil.md).

    pil.py --elf build/cross/cm4f/pil.elf --shift 7 --out build/pil [--scenario NAME ...] [--duration-s S]

For each scenario: the same world, sea and seed twice, once with the node compiled for the host in float
(``--transport virtual --variant float``: cffi, python-can virtual bus, in-memory MAVLink) and once with the
node's board image in QEMU (``--transport pil``). Every metric of metrics.json is compared with the tolerance of
the replay conformance (tools/wcet/budget.toml [conformance]: |pil - host| <= atol + rtol |host|, rtol = 1e-4;
atol per metric: holdfast_sil.transport.pil.METRIC_ATOL), and the ship's trajectory and tau_c bit for bit (the
float build computes its elementary functions itself, firmware/core/dp_mathf.c, so both builds round alike:
docs/pil.md, D-PIL-2). Both nodes take their local datum from the first position fix, as the board does. Writes
report.json and report.md; exits 1 when a period was missed, the board did not stop cleanly, a metric is outside
the tolerance or a budget of [pil] is exceeded; runs that are within tolerance but not bit-identical are reported
as a goal not met.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO / "sil"))

from holdfast_sil import metrics as metmod  # noqa: E402
from holdfast_sil import sim  # noqa: E402
from holdfast_sil.scenario import load_scenario  # noqa: E402
from holdfast_sil.transport.lockstep import WireLink  # noqa: E402
from holdfast_sil.transport.pil import METRIC_ATOL, PilLink, compare_metrics  # noqa: E402

SCENARIOS = ("case2-ftc-ado-ads", "case2-ftc-ado-ads-kchi-half")

def image_sizes(elf: Path) -> dict[str, int]:
    """Flash and RAM of the whole image from its section headers (arm-none-eabi-size -A)."""
    out = subprocess.run(["arm-none-eabi-size", "-A", str(elf)], capture_output=True, text=True, check=True).stdout
    sec: dict[str, int] = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[0].startswith(".") and parts[1].isdigit():
            sec[parts[0]] = int(parts[1])
    flash = sum(sec.get(s, 0) for s in (".isr_vector", ".text", ".ARM.extab", ".ARM.exidx", ".data"))
    ram = sec.get(".data", 0) + sec.get(".bss", 0)
    return {"flash_bytes": flash, "ram_static_bytes": ram, "stack_reserved_bytes": sec.get(".stack", 0),
            "text": sec.get(".text", 0), "data": sec.get(".data", 0), "bss": sec.get(".bss", 0)}


def run_pair(name: str, duration_s: float | None, elf: Path, shift: int) -> dict[str, Any]:
    over = {"duration_s": duration_s} if duration_s else None
    scn = load_scenario(name, over)
    n = len(scn.specs)
    # the board takes its datum from the first fix (no datum parameter): the reference node does the same
    ref_link = WireLink(scn.ctrl_cfg, n, "float", can_kind="virtual", node_datum=False)
    try:
        ref_res = sim.run(scn, link=ref_link, variant="float")
        ref = metmod.from_result(ref_res)
    finally:
        ref_link.close()
    pil_link = PilLink(scn.ctrl_cfg, n, "float", elf=elf, shift=shift)
    try:
        res = sim.run(scn, link=pil_link, variant="float")
        pil = metmod.from_result(res)
        div = divergence(ref_res, res)
        meas = pil_link.measurements()
        pil_link.stop()
        meas["exit_code"] = pil_link.exit_code
        meas["stop_frames"] = len(pil_link.stop_frames)
        meas["engage_periods"] = pil_link.n_engage_periods
    finally:
        pil_link.close()
    for m in (ref, pil):
        m.pop("units", None)
    return {"scenario": name, "duration_s": scn.duration_s, "host_float": ref, "pil": pil, "measured": meas,
            "divergence": div,
            "wall_s": {"host_float": ref["wall_s"], "pil": pil["wall_s"]}}


def divergence(ref: Any, pil: Any) -> dict[str, Any]:
    """Where the free runs part: the first period whose tau_c is outside the replay conformance's per-step
    tolerance (atol 1e-4 tau_ref + rtol 1e-4, tau_ref = (f_ref, f_ref, f_ref l_ref)), and the position and heading
    differences before it and over the whole run."""
    tau_ref = np.array([65e3, 65e3, 65e3 * 23.0])
    d = np.abs(pil.out["tau_c"] - ref.out["tau_c"])
    bad = np.flatnonzero((d > 1e-4 * tau_ref + 1e-4 * np.abs(ref.out["tau_c"])).any(axis=1))
    k = int(bad[0]) if bad.size else None
    de = np.abs(pil.eta - ref.eta)
    upto = slice(0, k if k is not None else len(ref.t))
    # bit for bit: the same node in the same float32 arithmetic (dp_mathf.c: no C library in the results)
    ne = np.flatnonzero((pil.out["tau_c"] != ref.out["tau_c"]).any(axis=1) | (pil.eta != ref.eta).any(axis=1))
    return {"identical": not ne.size, "first_step_different": int(ne[0]) if ne.size else None,
            "first_step_outside": k, "t_first_outside_s": None if k is None else float(ref.t[k]),
            "max_pos_diff_m": float(de[:, :2].max()), "max_heading_diff_deg": float(np.degrees(de[:, 2].max())),
            "max_pos_diff_before_m": float(de[upto, :2].max()) if k != 0 else 0.0}


def fmt(x: float | None) -> str:
    if x is None:
        return "-"
    if x == 0.0 or (1e-3 <= abs(x) < 1e6):
        return f"{x:.6g}"
    return f"{x:.4e}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--elf", type=Path, required=True)
    ap.add_argument("--shift", type=int, default=7)
    ap.add_argument("--out", type=Path, default=Path("build/pil"))
    ap.add_argument("--budget", type=Path, default=HERE / "budget.toml")
    ap.add_argument("--scenario", action="append", help="scenario (repeatable); default: Case 2 and the default")
    ap.add_argument("--duration-s", type=float, help="shorten every run (a quick look; not the PIL set)")
    a = ap.parse_args()
    budget = tomllib.loads(a.budget.read_text())
    rtol = float(budget["conformance"]["rtol"])
    clock = budget["clock"]
    pb = budget.get("pil", {})
    a.out.mkdir(parents=True, exist_ok=True)
    runs = []
    failures: list[str] = []
    goals_missed: list[str] = []
    for name in a.scenario or SCENARIOS:
        print(f"== PIL {name}: in-process float, then the board image in QEMU", flush=True)
        r = run_pair(name, a.duration_s, a.elf, a.shift)
        r["comparison"] = compare_metrics(r["host_float"], r["pil"], rtol)
        bad = [c for c in r["comparison"] if not c["ok"]]
        r["metrics_within_tolerance"] = not bad
        if bad:  # issue 13's goal (D-PIL-2): met since the float build has its own elementary functions
            failures.append(f"{name}: {len(bad)} of {len(r['comparison'])} metrics outside the replay tolerance "
                            f"(tau_c first outside at t = {r['divergence']['t_first_outside_s']} s)")
        if not r["divergence"]["identical"]:
            goals_missed.append(f"{name}: the runs are not bit-identical (first difference at period "
                                f"{r['divergence']['first_step_different']})")
        if r["measured"].get("exit_code") != 0 or r["measured"].get("stop_frames") != 4:
            failures.append(f"{name}: board exit {r['measured'].get('exit_code')}, "
                            f"{r['measured'].get('stop_frames')} stop frames")
        if r["measured"].get("missed", 0) != 0:
            failures.append(f"{name}: {r['measured']['missed']} missed periods")
        runs.append(r)
    sizes = image_sizes(a.elf)
    worst = max(runs, key=lambda r: r["measured"]["worst_total"])
    w = worst["measured"]
    dt = 0.1
    load = {f"cpi_{c:g}": w["worst_total"] * c / (dt * clock["cm4f_hz"]) for c in (clock["cpi_low"],
                                                                                 clock["cpi_high"])}
    summary = {"worst_tick_instructions": w["worst_total"], "worst_tick_phases": w["worst_phases"],
               "worst_scenario": worst["scenario"], "worst_k": w["worst_k"],
               "cpu_load_at_hz": clock["cm4f_hz"], "control_rate_hz": 1.0 / dt, "cpu_load": load,
               "stack_hwm_bytes": max(r["measured"]["stack_hwm_bytes"] for r in runs),
               "missed": sum(r["measured"]["missed"] for r in runs), **sizes}
    checks = [("worst_tick_instructions", summary["worst_tick_instructions"], pb.get("tick_max_instructions")),
              ("stack_hwm_bytes", summary["stack_hwm_bytes"], pb.get("stack_bytes_max")),
              ("flash_bytes", summary["flash_bytes"], pb.get("flash_bytes_max")),
              ("ram_static_bytes", summary["ram_static_bytes"], pb.get("ram_bytes_max"))]
    for what, v, lim in checks:
        if lim is not None and v > lim:
            failures.append(f"{what} {v} > budget {lim}")
    hi = f"cpi_{clock['cpi_high']:g}"
    if pb.get("cpu_load_goal") is not None and load[hi] > pb["cpu_load_goal"]:
        failures.append(f"CPU load {load} above the goal {pb['cpu_load_goal']}")
    summary["metrics_within_tolerance"] = {r["scenario"]: r["metrics_within_tolerance"] for r in runs}
    rep = {"shift": a.shift, "machine": "mps2-an386", "rtol": rtol, "atol": METRIC_ATOL, "runs": runs,
           "summary": summary, "failures": failures, "goals_missed": goals_missed}
    (a.out / "report.json").write_text(json.dumps(rep, indent=1))
    lines = ["# PIL: the board image (QEMU mps2-an386, Cortex-M4F) against the in-process float build", ""]
    for r in runs:
        m = r["measured"]
        lines += [f"## {r['scenario']} ({r['duration_s']:g} s; engage {m['engage_periods']} periods)", "",
                  "| metric | in-process float | PIL | abs diff | tolerance | ok |", "|---|---|---|---|---|---|"]
        for c in r["comparison"]:
            lines.append(f"| {c['metric']} | {fmt(c['host_float'])} | {fmt(c['pil'])} | {fmt(c['diff'])} | "
                         f"{fmt(c['tol'])} | {'yes' if c['ok'] else 'NO'} |")
        dv = r["divergence"]
        lines += ["", "bit-identical (ship trajectory and tau_c, every period): "
                      + ("yes" if dv["identical"] else f"no, first difference at period {dv['first_step_different']}")]
        lines += ["", f"free runs part: tau_c first outside the per-step replay tolerance at t = "
                      f"{dv['t_first_outside_s']} s (period {dv['first_step_outside']}); position difference "
                      f"{dv['max_pos_diff_before_m']:.2e} m before it, {dv['max_pos_diff_m']:.3f} m at most over the "
                      f"run; heading {dv['max_heading_diff_deg']:.3f} deg at most"]
        lines += ["", f"ticks {m['ticks']}, missed {m['missed']}, worst tick {m['worst_total']} instructions "
                      f"(rx {m['worst_phases']['rx']}, tick {m['worst_phases']['tick']}, tx {m['worst_phases']['tx']})"
                      f" at k = {m['worst_k']}, stack high-water {m['stack_hwm_bytes']} bytes, MAVLink out "
                      f"{m['mav_bytes_out']} bytes, CAN out {m['can_frames_out']} frames, lost {m['lost']}, refused "
                      f"{m['refused']}, stop frames {m['stop_frames']}, exit {m['exit_code']}; wall: host "
                      f"{r['wall_s']['host_float']:.1f} s, PIL {r['wall_s']['pil']:.1f} s", ""]
    lines += ["## The board image", "",
              f"worst node tick with traffic: {summary['worst_tick_instructions']} instructions "
              f"({summary['worst_scenario']}, k = {summary['worst_k']}); CPU load at "
              f"{clock['cm4f_hz'] / 1e6:g} MHz and 10 Hz: {100 * load['cpi_1']:.2f} % (CPI 1) .. "
              f"{100 * load[hi]:.2f} % (CPI {clock['cpi_high']:g}); stack high-water "
              f"{summary['stack_hwm_bytes']} bytes; flash {summary['flash_bytes']} bytes; static RAM "
              f"{summary['ram_static_bytes']} bytes + {summary['stack_reserved_bytes']} bytes of stack", ""]
    lines += ["goals not met: " + ("; ".join(goals_missed) if goals_missed else "none"), "",
              "failures: " + ("; ".join(failures) if failures else "none")]
    (a.out / "report.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
