#!/usr/bin/env python3
"""Worst-case instruction counts, stack and memory of the control step on the Cortex-M4F (and M7), in QEMU.

    wcet.py --cross-dir build/cross --out build/wcet --budget tools/wcet/budget.toml [--quick] [--shift 10]

1. input sets: the paper's scenarios and the at-sea scenarios through the estimator (AT_SEA) run in the SIL
   (float32 core, the reference configuration's allocator cap) and recorded; adversarial cases (largest
   errors, reversals, failed thrusters, calm-then-kick, rejected NaN/Inf/out-of-range inputs, random episodes,
   a lowered allocator cap that is really hit);
2. each set is replayed on the real dp_ctrl_step of the cross build in QEMU (firmware/port/cortex-m/replay_main.c)
   and on the host float32 build; the outputs must agree within the stated tolerance on every step;
3. a worst-case search tries to beat the maximum: random episodes, host-screened episodes that need the most
   allocator iterations, and mutations of the worst steps found so far, each measured on the target;
4. the allocator's bound by construction: fixed part + cap x the largest per-iteration cost seen in the probes;
5. memory (sizes.py), static stack (stack.py) and the measured stack high-water mark;
6. report.json + report.md in --out; exit 1 if a budget of --budget is exceeded or conformance fails.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parents[1] / "sil"))

import inputs  # noqa: E402
import qemu  # noqa: E402
import replay  # noqa: E402
import sizes  # noqa: E402
import stack  # noqa: E402
from holdfast_sil import record as rec  # noqa: E402

MACHINES = {"cm4f": "mps2-an386", "cm7": "mps2-an500"}
STATUS = {0: "OK", -2: "NANINF", -3: "RANGE"}
FLAG_ALLOC_CAP = 1 << 1  # DP_CTRL_FLAG_ALLOC_CAP: a cap hit is a flag of a DP_OK step (one status rule)
#: report groups of the replay phases (the DP_PHASE_MARK intervals of dp_ctrl_step, in its order)
PHASE_GROUPS = {
    "validation and feedback": ["validate_feedback"],
    "observer output": ["obs_output"],
    "law": ["law_compute"],
    "allocator": ["alloc_solve"],
    "state updates": ["state_update"],
}


@dataclass
class Run:
    """One case replayed on one target, with its conformance result."""

    case: inputs.Case
    target: str
    rp: replay.Replay
    conf: dict[str, Any] | None       # one step at a time from the host's state (SYNC records)
    free: dict[str, Any] | None       # free-running trajectories (informational: sliding-mode divergence)


def stats(x: np.ndarray) -> dict[str, float]:
    if len(x) == 0:
        return {"max": 0, "p99": 0, "median": 0, "n": 0}
    return {"max": int(np.max(x)), "p99": float(np.percentile(x, 99)), "median": float(np.median(x)), "n": len(x)}


def tolerance(budget: dict[str, Any], ctrl_cfg: dict[str, Any]) -> replay.Tolerance:
    """Per-field absolute tolerances scaled by the case's own full scale (thrust, tau_ref, ...)."""
    c = budget["conformance"]
    f_ref = float(ctrl_cfg["alloc"]["f_ref_N"])
    tau_ref = f_ref * float(ctrl_cfg["alloc"]["l_ref_m"])
    return replay.Tolerance(float(c["rtol"]), {
        "f_cmd_N": float(c["f_cmd_fs"]) * f_ref, "alpha_cmd_rad": float(c["alpha_cmd_fs"]) * math.pi,
        "tau_c": float(c["tau_c_fs"]) * tau_ref, "d_hat": float(c["d_hat_fs"]) * tau_ref,
        "chi": float(c["chi_atol"]), "s_v": float(c["s_v_atol"])})


class Campaign:
    def __init__(self, a: argparse.Namespace, budget: dict[str, Any]) -> None:
        self.a = a
        self.budget = budget
        self.out: Path = a.out
        self.runs: list[Run] = []
        self.rec_dir = self.out / "recordings"
        self.rec_dir.mkdir(parents=True, exist_ok=True)
        self.t_qemu = 0.0

    def replay_case(self, case: inputs.Case, conform: bool = True) -> list[Run]:
        path = self.rec_dir / (case.name.replace(":", "_").replace("/", "_") + ".hfrec")
        rec.write(path, case.n_thr, case.records, case.cfg, rec.SOURCE_FLOAT)
        tol = tolerance(self.budget, case.ctrl_cfg)
        host_free = replay.run_host(rec.read(path)) if conform else None
        spath = path.with_suffix(".sync.hfrec")
        host_sync = None
        if conform:
            replay.make_sync(rec.read(path), spath)
            host_sync = replay.run_host(rec.read(spath))
        runs = []
        for t in self.a.targets:
            elf = self.a.cross_dir / t / "replay.elf"
            t0 = time.perf_counter()
            rp = replay.run_target(elf, MACHINES[t], self.a.shift, path)
            rps = replay.run_target(elf, MACHINES[t], self.a.shift, spath) if conform else None
            self.t_qemu += time.perf_counter() - t0
            if len(rp.step) != case.n_steps:
                raise replay.ReplayError(f"{case.name}: {len(rp.step)} steps replayed, {case.n_steps} recorded")
            conf = replay.conformance(rps, host_sync, tol) if rps is not None and host_sync else None
            free = replay.conformance(rp, host_free, tol) if host_free else None
            runs.append(Run(case, t, rp, conf, free))
        self.runs.extend(runs)
        return runs

    def steps(self, target: str) -> list[tuple[Run, int]]:
        return [(r, i) for r in self.runs if r.target == target for i in range(len(r.rp.step))]

    def worst(self, target: str, k: int = 1, group: str | None = None) -> list[tuple[Run, int]]:
        cand = []
        for r in self.runs:
            if r.target != target or (group is not None and not r.case.name.startswith(group)):
                continue
            idx = np.argsort(-r.rp.step, kind="stable")[:k]
            cand += [(int(r.rp.step[i]), r, int(i)) for i in idx]
        cand.sort(key=lambda c: -c[0])
        return [(r, i) for _, r, i in cand[:k]]


def describe(run: Run, i: int) -> dict[str, Any]:
    rows = run.case.records
    steps = rows[(rows["kind"] == rec.KIND_STEP) | (rows["kind"] == rec.KIND_PROBE)]
    r = steps[i]
    n = run.case.n_thr
    e = np.array(r["eta"], dtype=float) - np.array(r["eta_d"], dtype=float)
    return {
        "case": run.case.name, "episode": run.case.episode[i], "step": run.case.index[i],
        "instructions": int(run.rp.step[i]), "status": STATUS.get(int(run.rp.status[i]), int(run.rp.status[i])),
        "flags": int(run.rp.flags[i]), "alloc_iter": int(run.rp.alloc_iter[i]),
        "stack_bytes": int(run.rp.stack[i]),
        "inputs": {"eta": [float(x) for x in r["eta"]], "nu": [float(x) for x in r["nu"]],
                   "eta_d": [float(x) for x in r["eta_d"]], "e_eta": [float(x) for x in e],
                   "f_fb_N": [float(x) for x in r["f_fb_N"][:n]],
                   "alpha_fb_rad": [float(x) for x in r["alpha_fb_rad"][:n]], "avail_mask": int(r["avail_mask"])},
        "phases": {g: int(sum(run.rp.phases[p][i] for p in ps)) for g, ps in PHASE_GROUPS.items()},
    }


def alloc_bound(c: Campaign, target: str, cap: int) -> dict[str, Any]:
    """Bound of the step by construction: non-allocator part + allocator fixed part + the QP's iterations."""
    incr: list[tuple[int, int, str]] = []   # (cost of one more iteration, qp size, where)
    first: list[int] = []
    fixed: list[tuple[int, str]] = []      # (allocator fixed part, where)
    nonalloc: list[tuple[int, str]] = []   # (step - allocator, where)
    n_probes = 0
    for r in c.runs:
        if r.target != target:
            continue
        rp = r.rp
        acc = rp.status == 0
        na = rp.step - rp.phases["alloc_solve"]
        if np.any(acc):
            k = int(np.argmax(np.where(acc, na, np.iinfo(np.int64).min)))
            nonalloc.append((int(na[k]), f"{r.case.name}/{r.case.episode[k]}@{r.case.index[k]}"))
        for i, pr in rp.probes.items():
            if not pr:
                continue
            n_probes += 1
            first.append(pr[0][1])
            for (u0, c0), (u1, c1) in itertools.pairwise(pr):
                if u1 == u0 + 1:
                    incr.append((c1 - c0, rp.probe_n[i], f"{r.case.name}/{r.case.episode[i]}@{r.case.index[i]}"))
            it = int(rp.alloc_iter[i])
            qp_actual = next((cc for (u, cc) in pr if u == it), None)
            if qp_actual is not None and rp.phases["alloc_solve"][i] > 0:
                fixed.append((int(rp.phases["alloc_solve"][i]) - qp_actual,
                              f"{r.case.name}/{r.case.episode[i]}@{r.case.index[i]}"))
    if not incr or not first or not fixed:
        return {"probes": n_probes, "error": "no allocator probes with more than one iteration"}
    imax = max(incr)
    res = {
        "cap": cap, "probes": n_probes, "iteration_samples": len(incr),
        "per_iteration_max": imax[0], "per_iteration_max_at": imax[2], "qp_size": imax[1],
        "per_iteration_median": float(np.median([x[0] for x in incr])),
        "first_solve_max": int(max(first)), "alloc_fixed_max": max(fixed)[0], "alloc_fixed_max_at": max(fixed)[1],
        "non_alloc_max": max(nonalloc)[0], "non_alloc_max_at": max(nonalloc)[1],
    }
    res["qp_bound"] = res["first_solve_max"] + (cap - 1) * res["per_iteration_max"]
    res["alloc_bound"] = res["alloc_fixed_max"] + res["qp_bound"]
    res["step_bound"] = res["non_alloc_max"] + res["alloc_bound"]
    res["formula"] = (f"step <= non-allocator max {res['non_alloc_max']} + allocator fixed part "
                      f"{res['alloc_fixed_max']} + first QP iteration (with set-up) {res['first_solve_max']} + "
                      f"({cap} - 1) x per-iteration max {res['per_iteration_max']} = {res['step_bound']}")
    return res


def node_costs(elf: Path, machine: str, shift: int) -> dict[str, Any]:
    """The node image (firmware/port/cortex-m/node_main.c): per-tick cost of dp_node_tick and the queue drains,
    without wire traffic (STANDBY: the controller step does not run)."""
    if not elf.exists():
        return {"note": "the node is not cross-built (no firmware/node sources or mk/node.mk)"}
    text = qemu.run(elf, machine, shift, [], 120.0)
    cal: dict[str, int] = {}
    vals: dict[str, list[int]] = {}
    for line in text.splitlines():
        p = line.split()
        if len(p) == 3 and p[0] == "CAL":
            cal[p[1]] = int(p[2])
        elif len(p) == 4 and p[0] == "NODE":
            vals.setdefault(p[1], []).append(int(p[3]))
    if set(cal) != {"empty", "nop1000", "nop2000"} or not {"tick", "tx_can", "tx_mav"} <= set(vals):
        raise qemu.QemuError(f"{elf}: node output lacks the CAL lines or the tick/tx_can/tx_mav measurements:\n"
                             + text)
    ctr = qemu.make_counter(qemu.COUNTER_ICOUNT, 25_000_000, cal["empty"], cal["nop1000"], cal["nop2000"], shift)
    res: dict[str, Any] = {k: stats(np.array([ctr.count(x) for x in v])) for k, v in vals.items()}
    res["note"] = ("dp_node_tick without wire traffic (STANDBY: watchdogs, alarms, command/status frames, "
                   "telemetry; the controller step is not run), and the two queue drains; with traffic add the "
                   "step and the frame decoding")
    return res


def search(c: Campaign, cfg: dict[str, Any], rounds: int, n_mut: int, n_proxy: int, seed: int) -> dict[str, Any]:
    t = c.a.targets[0]
    rng = np.random.default_rng(seed)
    hist = []
    best0 = c.worst(t)[0]
    best_val = int(best0[0].rp.step[best0[1]])
    hist.append({"stage": "before search", "max": best_val, "at": describe(*best0)["case"]})
    # random
    c.replay_case(inputs.case_random(cfg, n_episodes=max(10, n_proxy // 20), n_steps=20, seed=seed + 1))
    w = c.worst(t)[0]
    v = int(w[0].rp.step[w[1]])
    hist.append({"stage": "random episodes", "max": v, "beat": v > best_val})
    best_val = max(best_val, int(w[0].rp.step[w[1]]))
    # host-screened: random episodes on the host, keep the steps that need the most allocator iterations
    b = inputs.CaseBuilder("search:proxy", "host-screened episodes", cfg)
    scored: list[tuple[int, int, int]] = []
    for j in range(n_proxy):
        inputs.random_episode(b, rng, f"p{j}", 20, probe=False)
    its = b.case().records
    steps = its[its["kind"] != rec.KIND_INIT]
    order = np.argsort(-steps["alloc_iter"].astype(np.int64), kind="stable")[:24]
    pool = b.case()
    scored = [(int(steps["alloc_iter"][i]), i, 0) for i in order]
    top = inputs.CaseBuilder("search:max-iterations", f"the 24 of {n_proxy * 20} host-screened random steps that "
                             "need the most allocator iterations, with their episode prefix", cfg)
    for _, i, _ in scored:
        inputs.replay_prefix(top, pool, pool.episode[i], pool.index[i], None, tag=f"/s{i}")
    c.replay_case(top.case())
    w = c.worst(t)[0]
    hist.append({"stage": "host-screened (most allocator iterations)", "max": int(w[0].rp.step[w[1]]),
                 "beat": int(w[0].rp.step[w[1]]) > best_val, "max_iterations_screened": int(scored[0][0])})
    best_val = max(best_val, int(w[0].rp.step[w[1]]))
    # targeted: mutate the last input of the worst steps so far (each with its own configuration)
    for rd in range(rounds):
        builders: dict[bytes, inputs.CaseBuilder] = {}
        for run, i in c.worst(t, k=4):
            mb = builders.get(run.case.cfg)
            if mb is None:
                mb = inputs.CaseBuilder(f"search:mutate{rd}.{len(builders)}", f"round {rd}: up to {n_mut} mutations "
                                        "of the last input of each of the 4 worst steps", run.case.ctrl_cfg)
                builders[run.case.cfg] = mb
            # a late step of a long episode is re-run from its INIT: keep each seed's mutants to ~6000 steps
            n_this = max(2, min(n_mut, 6000 // (run.case.index[i] + 1)))
            for j in range(n_this):
                inputs.replay_prefix(mb, run.case, run.case.episode[i], run.case.index[i],
                                     inputs.mutator(rng, run.case.ctrl_cfg, run.case.n_thr),
                                     tag=f"/m{rd}.{len(mb.episode)}.{j}")
        for mb in builders.values():
            c.replay_case(mb.case())
        w = c.worst(t)[0]
        v = int(w[0].rp.step[w[1]])
        hist.append({"stage": f"mutation round {rd}", "max": v, "beat": v > best_val})
        best_val = max(best_val, v)
    return {"history": hist, "final_max": best_val}


def markdown(rep: dict[str, Any]) -> str:
    L = ["# holdfast WCET and memory report", ""]
    L.append(f"Counter: {rep['counter']}. Estimates in microseconds are **estimates** from the cycle model "
             f"stated below, not measurements.")
    L.append("")
    for t, tr in rep["targets"].items():
        L.append(f"## {t} ({MACHINES[t]})")
        L.append("")
        L.append("| input set | steps | max | p99 | median | max stack B | max alloc iter | cap hits | rejected |")
        L.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
        for name, s in tr["per_case"].items():
            L.append(f"| {name} | {s['n']} | {s['max']} | {s['p99']:.0f} | {s['median']:.0f} | {s['stack_max']} | "
                     f"{s['alloc_iter_max']} | {s['cap_hits']} | {s['rejected']} |")
        a = tr["all"]
        L.append(f"| **all** | {a['n']} | **{a['max']}** | {a['p99']:.0f} | {a['median']:.0f} | {tr['stack_max']} "
                 "| | | |")
        L.append("")
        L.append("Per phase (instructions, all accepted steps):")
        L.append("")
        L.append("| phase | max | p99 | median |")
        L.append("|---|---:|---:|---:|")
        for g, s in tr["phases"].items():
            L.append(f"| {g} | {s['max']} | {s['p99']:.0f} | {s['median']:.0f} |")
        L.append("")
        w = tr["worst"]
        L.append(f"Worst step: **{w['instructions']}** instructions, {w['case']} / {w['episode']} step {w['step']} "
                 f"(status {w['status']}, {w['alloc_iter']} allocator iterations, mask {w['inputs']['avail_mask']:b},"
                 f" e_eta = {[round(x, 3) for x in w['inputs']['e_eta']]}).")
        L.append("")
        if "bound" in tr:
            b = tr["bound"]
            if "formula" in b:
                L.append(f"Bound by construction: {b['formula']} instructions "
                         f"(per-iteration max measured at {b['per_iteration_max_at']}, {b['iteration_samples']} "
                         f"iteration samples from {b['probes']} probes; non-allocator max at "
                         f"{b['non_alloc_max_at']}, allocator fixed part max at {b['alloc_fixed_max_at']}).")
                L.append("")
            else:
                L.append(f"Bound by construction: none ({b.get('error')}).")
                L.append("")
        if "estimate_us" in tr:
            e = tr["estimate_us"]
            L.append(f"Estimate at {e['clock_hz'] / 1e6:.0f} MHz ({e['model']}): worst measured step "
                     f"{e['worst_low']:.0f}-{e['worst_high']:.0f} us; bound {e['bound_low']:.0f}-"
                     f"{e['bound_high']:.0f} us.")
            L.append("")
    s = rep["search"]
    L.append("## Worst-case search")
    L.append("")
    for h in s["history"]:
        L.append(f"- {h['stage']}: max {h['max']}" + (" (beat the previous maximum)" if h.get("beat") else ""))
    L.append("")
    L.append("## Conformance (target vs host float32)")
    L.append("")
    cf = rep["conformance"]
    L.append(f"One step at a time from the host's state (SYNC records), targets {cf['targets_checked']}: "
             f"{cf['steps']} steps compared, {cf['failed_steps']} outside tolerance; status/flags/iteration "
             f"mismatches: {cf['discrete_mismatches']}. Tolerance: |target - host| <= atol + {cf['rtol']} |host|, "
             f"atol per field ('_fs': fraction of full scale f_ref, tau_ref = (f_ref, f_ref, f_ref l_ref), pi): "
             f"{cf['atol']}.")
    L.append("")
    fr = cf["free_running"]
    L.append(f"Free-running (each build on its own trajectory, informational): {fr['steps_outside_tolerance']} of "
             f"{fr['steps']} steps outside the same tolerance; diverged cases (first step): "
             + (", ".join(f"{k} ({v['first_step']})" for k, v in fr["cases_diverged"].items()) or "none") + ".")
    L.append("")
    L.append("| field | max abs diff | max diff / tolerance |")
    L.append("|---|---:|---:|")
    for k, v in cf["fields"].items():
        L.append(f"| {k} | {v['max_abs_diff']:.3g} | {v['max_diff_over_tolerance']:.3g} |")
    L.append("")
    m = rep["memory"]
    L.append("## Memory")
    L.append("")
    L.append("| target | core flash B (own + lib) | controller state B | static stack B | measured stack B |")
    L.append("|---|---:|---:|---:|---:|")
    for t, mm in m.items():
        L.append(f"| {t} | {mm['core_flash_bytes']} ({mm['core_flash_own_bytes']} + {mm['core_flash_lib_bytes']}) "
                 f"| {mm['structs'].get('dp_ctrl_t')} | {mm['stack_static']} | {mm['stack_measured']} |")
    L.append("")
    L.append("Per module (objects, before --gc-sections; cm4f): " + ", ".join(
        f"{k} {v['text']}/{v['data']}/{v['bss']}" for k, v in sorted(m[next(iter(m))]["objects"].items())))
    L.append("")
    L.append("Struct sizes (cm4f): " + ", ".join(f"{k} {v}" for k, v in sorted(m[next(iter(m))]["structs"].items())))
    L.append("")
    L.append("## Budgets (tools/wcet/budget.toml) and goals")
    L.append("")
    L.append("| check | value | budget | goal | |")
    L.append("|---|---:|---:|---:|---|")
    for b in rep["budget_checks"]:
        L.append(f"| {b['name']} | {b['value']} | {b['budget']} | {b.get('goal', '')} | "
                 f"{'ok' if b['ok'] else 'EXCEEDED'}{'' if b.get('goal_met', True) else ', goal not met'} |")
    L.append("")
    return "\n".join(L)


#: holdfast scenarios beyond the paper's whose allocator path differs (D-ALLOC-9 bias terms, D-ALLOC-10 kinds)
ALLOC_VARIANTS = ("case2-ftc-ado-ads-kchi-half-bias", "case2-ftc-ado-ads-kchi-half-rev")
#: the at-sea configuration in the budgeted set: realistic sensors through the core's estimator (WAVE_FILTER mode;
#: the recordings carry meas_flags and the sample lags); its QPs meet heavier active-set iterations than the paper's.
#: (scenario, overrides): the hs25 file pulls its azimuths toward an X pattern (D-SEA-6); the same sea with the
#: paper's allocator cost is kept beside it, since its trajectories give the heavier per-iteration costs. The
#: PID law at sea with the estimator's explicit (Kalman-designed) yaw gains covers that law and that estimator path;
#: the Doppler-log file the velocity-aided path (D-NAV-14: a velocity correction before the position one).
AT_SEA: tuple[tuple[str, dict[str, Any]], ...] = (
    ("seagoing-hs25-est", {}), ("seagoing-hs25-est", {"config.alloc.U_bias": 0.0}), ("seagoing-hs40-est", {}),
    ("seagoing-hs25-est-pid-kalman", {}), ("seagoing-hs25-est-dvl", {}))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cross-dir", type=Path, default=Path("build/cross"))
    ap.add_argument("--out", type=Path, default=Path("build/wcet"))
    ap.add_argument("--budget", type=Path, default=HERE / "budget.toml")
    ap.add_argument("--shift", type=int, default=10)
    ap.add_argument("--targets", default="cm4f,cm7")
    ap.add_argument("--quick", action="store_true", help="shorter scenarios and a smaller search")
    ap.add_argument("--seed", type=int, default=1034)
    ap.add_argument("--pil-report", type=Path, default=Path("build/pil/report.json"),
                    help="the whole node's per-tick figures with traffic, from `make pil` (included when present)")
    ap.add_argument("--alloc-variants", action="store_true",
                    help="also replay the biased and reversible-thruster scenarios (not in the budgeted set)")
    ap.add_argument("--scenario", action="append", default=[], metavar="NAME",
                    help="also replay this scenario, e.g. another vessel's (supply76-case2: its vessel file's "
                         "configuration travels in the replay records); repeatable; not in the budgeted set")
    a = ap.parse_args()
    a.targets = a.targets.split(",")
    budget = tomllib.loads(a.budget.read_text())
    t_start = time.perf_counter()
    c = Campaign(a, budget)
    from holdfast_sil import scenario

    dur = 120.0 if a.quick else None
    print(f"wcet: replaying on {', '.join(a.targets)} (QEMU -icount shift={a.shift})")
    # the paper's scenarios; with --alloc-variants also holdfast's allocator variants (thrust bias, reversible
    # thrusters: D-ALLOC-9, -10), whose free QP sets are larger (docs/allocation.md section 12)
    # every set runs the reference configuration's allocator cap (D-ALLOC-7), the paper's scenarios too (their
    # files solve to convergence; the bound below is the shipped firmware's)
    cfg = inputs.default_ctrl_cfg()
    runs: list[tuple[str, dict[str, Any]]] = [(n, {}) for n in scenario.PAPER_SCENARIOS]
    runs += [*AT_SEA, *((n, {}) for n in (*(ALLOC_VARIANTS if a.alloc_variants else ()), *a.scenario))]
    for name, over in runs:
        c.replay_case(inputs.scenario_case(name, dur, probe_every=25, max_iter=int(cfg["alloc"]["max_iter"]),
                                           overrides=over))
    for case in (inputs.case_large_errors(cfg), inputs.case_reversal(cfg), inputs.case_thruster_failure(cfg),
                 inputs.case_calm_then_kick(cfg), inputs.case_rejected(cfg),
                 inputs.case_random(cfg, n_episodes=20 if a.quick else 60, n_steps=30, seed=a.seed),
                 inputs.case_alloc_cap({}, 1), inputs.case_alloc_cap({}, 2)):
        c.replay_case(case)
    srch = search(c, cfg, rounds=2 if a.quick else 4, n_mut=10 if a.quick else 25,
                  n_proxy=200 if a.quick else 1000, seed=a.seed)

    rep: dict[str, Any] = {"counter": f"QEMU -icount shift={a.shift}: SysTick ticks converted to instructions "
                           "(exact; tools/wcet/qemu.py)", "targets": {}, "search": srch}
    cap = int(cfg["alloc"]["max_iter"])
    clock = budget["clock"]
    for t in a.targets:
        runs = [r for r in c.runs if r.target == t]
        allsteps = np.concatenate([r.rp.step for r in runs])
        per_case = {}
        for r in runs:
            s = stats(r.rp.step)
            s["stack_max"] = int(r.rp.stack.max()) if len(r.rp.stack) else 0
            s["alloc_iter_max"] = int(r.rp.alloc_iter.max()) if len(r.rp.alloc_iter) else 0
            s["cap_hits"] = int(np.sum((r.rp.status == 0) & ((r.rp.flags & FLAG_ALLOC_CAP) != 0)))
            s["rejected"] = int(np.sum((r.rp.status == -2) | (r.rp.status == -3)))
            s["description"] = r.case.description
            per_case[r.case.name] = s
        ph = {}
        acc = [r.rp.status == 0 for r in runs]
        for g, names in PHASE_GROUPS.items():
            vals = np.concatenate([sum(r.rp.phases[p] for p in names)[m] for r, m in zip(runs, acc, strict=True)])
            ph[g] = stats(vals)
        rest = np.concatenate([(r.rp.step - sum(r.rp.phases[p] for ps in PHASE_GROUPS.values() for p in ps))[m]
                               for r, m in zip(runs, acc, strict=True)])
        ph["entry and exit (step - phases; the marks themselves count in the phases)"] = stats(rest)
        nc = node_costs(a.cross_dir / t / "node.elf", MACHINES[t], a.shift)
        if "tick" in nc:
            ph["node: dp_node_tick, no traffic (STANDBY)"] = nc["tick"]
            ph["node: dp_node_tx_can drain"] = nc["tx_can"]
            ph["node: dp_node_tx_mavlink drain"] = nc["tx_mav"]
        wr, wi = c.worst(t)[0]
        tr: dict[str, Any] = {"node": nc, "all": stats(allsteps), "per_case": per_case, "phases": ph,
                              "worst": describe(wr, wi),
                              "stack_max": int(max(r.rp.stack.max() for r in runs)),
                              "top5": [describe(r, i) for r, i in c.worst(t, k=5)]}
        tr["bound"] = alloc_bound(c, t, cap)
        hz = float(clock[f"{t}_hz"])
        lo, hi = float(clock["cpi_low"]), float(clock["cpi_high"])
        tr["estimate_us"] = {"clock_hz": hz, "model": f"cycles = instructions x CPI, CPI {lo}-{hi} "
                             "(zero-wait-state memory at CPI 1; see docs/wcet.md)",
                             "worst_low": tr["all"]["max"] * lo / hz * 1e6,
                             "worst_high": tr["all"]["max"] * hi / hz * 1e6,
                             "bound_low": tr["bound"].get("step_bound", 0) * lo / hz * 1e6,
                             "bound_high": tr["bound"].get("step_bound", 0) * hi / hz * 1e6}
        rep["targets"][t] = tr

    # conformance over every case of the first target (the targets share one recording per case)
    confs = [r.conf for r in c.runs if r.target == a.targets[0] and r.conf is not None]
    cf: dict[str, Any] = {"steps": sum(x["steps"] for x in confs),
                          "failed_steps": sum(x["failed_steps"] for x in confs),
                          "rtol": budget["conformance"]["rtol"],
                          "atol": {k: v for k, v in budget["conformance"].items() if k != "rtol"},
                          "discrete_mismatches": {k: sum(x["discrete_mismatches"][k] for x in confs)
                                                  for k in ("status", "flags", "alloc_iter")},
                          "fields": {}}
    for k in replay.REAL_FIELDS:
        cf["fields"][k] = {"max_abs_diff": max(x["fields"][k]["max_abs_diff"] for x in confs),
                           "max_diff_over_tolerance": max(x["fields"][k]["max_diff_over_tolerance"] for x in confs)}
    cf["per_case_failed"] = {f"{r.case.name} [{r.target}]": r.conf["failed_steps"] for r in c.runs
                             if r.conf and r.conf["failed_steps"]}
    frees = [r for r in c.runs if r.target == a.targets[0] and r.free is not None]
    cf["free_running"] = {"steps": sum(r.free["steps"] for r in frees),
                          "steps_outside_tolerance": sum(r.free["failed_steps"] for r in frees),
                          "cases_diverged": {r.case.name: {"first_step": r.free["first_failed"][0],
                                                           "steps": r.free["failed_steps"]}
                                             for r in frees if r.free["failed_steps"]}}
    # the M7 image must agree too
    cf["targets_checked"] = sorted({r.target for r in c.runs if r.conf is not None})
    cf["failed_steps_all_targets"] = sum(r.conf["failed_steps"] for r in c.runs if r.conf is not None)
    rep["conformance"] = cf

    mem = {}
    sz = sizes.collect(a.cross_dir)
    for t in a.targets:
        st = stack.analyse(a.cross_dir / t, "dp_ctrl_step", a.cross_dir / t / "replay.elf")
        m = sz[t]
        m["stack_static"] = st.bytes
        m["stack_static_path"] = st.path
        m["stack_static_problems"] = st.problems
        m["stack_measured"] = rep["targets"][t]["stack_max"]
        mem[t] = m
    rep["memory"] = mem

    # budgets and goals
    checks = []
    bs = budget["step"]
    for t in a.targets:
        tr = rep["targets"][t]
        if f"{t}_max_instructions" in bs:
            checks.append({"name": f"{t} worst measured step (instructions)", "value": tr["all"]["max"],
                           "budget": bs[f"{t}_max_instructions"], "goal": bs.get(f"{t}_goal_instructions")})
        if f"{t}_bound_instructions" in bs:
            # no bound (no usable allocator probes) is a failed check, not a skipped one
            checks.append({"name": f"{t} step bound by construction (instructions)",
                           "value": tr["bound"].get("step_bound"), "budget": bs[f"{t}_bound_instructions"],
                           "goal": bs.get(f"{t}_goal_instructions")})
        for g, lim in budget.get("phase", {}).get(t, {}).items():
            checks.append({"name": f"{t} phase {g} max (instructions)", "value": tr["phases"][g]["max"],
                           "budget": lim})
    mb = budget["memory"]
    for t in a.targets:
        m = mem[t]
        checks.append({"name": f"{t} controller state dp_ctrl_t (bytes)", "value": m["structs"]["dp_ctrl_t"],
                       "budget": mb["state_bytes_max"], "goal": mb.get("state_bytes_goal")})
        checks.append({"name": f"{t} step stack, static bound (bytes)", "value": m["stack_static"],
                       "budget": mb["stack_bytes_max"], "goal": mb.get("stack_bytes_goal")})
        checks.append({"name": f"{t} step stack, measured high-water (bytes)", "value": m["stack_measured"],
                       "budget": mb["stack_bytes_max"], "goal": mb.get("stack_bytes_goal")})
        checks.append({"name": f"{t} core flash (bytes)", "value": m["core_flash_bytes"],
                       "budget": mb["flash_bytes_max"], "goal": mb.get("flash_bytes_goal")})
    # the whole node with traffic on the board image (make pil, docs/pil.md): per-tick instructions, stack, memory
    pil = json.loads(a.pil_report.read_text())["summary"] if a.pil_report.exists() else None
    rep["pil"] = pil
    pb = budget.get("pil", {})
    if pil is not None:
        for name, key, lim in (("cm4f node tick with traffic, worst (instructions)", "worst_tick_instructions",
                                "tick_max_instructions"),
                               ("cm4f board image stack high-water (bytes)", "stack_hwm_bytes", "stack_bytes_max"),
                               ("cm4f board image flash (bytes)", "flash_bytes", "flash_bytes_max"),
                               ("cm4f board image static RAM (bytes)", "ram_static_bytes", "ram_bytes_max")):
            if lim in pb:
                checks.append({"name": name, "value": pil[key], "budget": pb[lim],
                               "goal": pb.get(lim.replace("_max", "_goal"))})
    for ch in checks:
        ch["ok"] = ch["value"] is not None and ch["value"] <= ch["budget"]
        if ch.get("goal") is not None:
            ch["goal_met"] = ch["value"] is not None and ch["value"] <= ch["goal"]
    problems = [f"{ch['name']}: {ch['value']} > budget {ch['budget']}" if ch["value"] is not None
                else f"{ch['name']}: no value (report.json says why)" for ch in checks if not ch["ok"]]
    if cf["failed_steps_all_targets"]:
        problems.append(f"conformance: {cf['failed_steps_all_targets']} steps outside tolerance "
                        f"({cf['per_case_failed']})")
    for t in a.targets:
        tr = rep["targets"][t]
        if "step_bound" in tr["bound"] and tr["all"]["max"] > tr["bound"]["step_bound"]:
            problems.append(f"{t}: a measured step ({tr['all']['max']}) exceeds the bound by construction")
        if mem[t]["stack_static"] is None or mem[t]["stack_measured"] > mem[t]["stack_static"]:
            problems.append(f"{t}: measured stack {mem[t]['stack_measured']} exceeds the static bound "
                            f"{mem[t]['stack_static']}")
        if mem[t]["stack_static_problems"]:
            problems.append(f"{t}: static stack analysis: {mem[t]['stack_static_problems']}")
    cap_cases = [n for n, s in rep["targets"][a.targets[0]]["per_case"].items() if n.startswith("adv:alloc-cap")]
    if not all(rep["targets"][a.targets[0]]["per_case"][n]["cap_hits"] > 0 for n in cap_cases):
        problems.append("an alloc-cap case never hit its cap")
    rep["budget_checks"] = checks
    rep["problems"] = problems
    rep["wall_s"] = {"total": time.perf_counter() - t_start, "qemu": c.t_qemu}
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "report.json").write_text(json.dumps(rep, indent=1, default=lambda o: o.tolist()
                                                  if isinstance(o, np.ndarray) else int(o)))
    md = markdown(rep)
    if pil is not None:
        md += ("\n## The whole node with traffic (PIL board image, docs/pil.md)\n\n"
               f"worst tick {pil['worst_tick_instructions']} instructions ({pil['worst_scenario']}, k = "
               f"{pil['worst_k']}; rx {pil['worst_tick_phases']['rx']}, tick {pil['worst_tick_phases']['tick']}, "
               f"tx {pil['worst_tick_phases']['tx']}); CPU at {pil['cpu_load_at_hz'] / 1e6:g} MHz, 10 Hz: "
               f"{100 * pil['cpu_load']['cpi_1']:.2f} % (CPI 1) .. {100 * pil['cpu_load']['cpi_2']:.2f} % (CPI 2); "
               f"stack high-water {pil['stack_hwm_bytes']} B; flash {pil['flash_bytes']} B; static RAM "
               f"{pil['ram_static_bytes']} B; missed periods {pil['missed']}\n")
    (a.out / "report.md").write_text(md)
    for t in a.targets:
        tr = rep["targets"][t]
        w = tr["worst"]
        print(f"wcet [{t}]: {tr['all']['n']} steps; max {tr['all']['max']} p99 {tr['all']['p99']:.0f} "
              f"median {tr['all']['median']:.0f} instructions; worst: {w['case']} / {w['episode']} step {w['step']}; "
              f"bound {tr['bound'].get('step_bound')}; stack {mem[t]['stack_measured']} measured / "
              f"{mem[t]['stack_static']} static; flash {mem[t]['core_flash_bytes']} B")
    print(f"wcet: conformance {cf['steps']} steps, {cf['failed_steps_all_targets']} outside tolerance; "
          f"report {a.out / 'report.md'} ({rep['wall_s']['total']:.0f} s, QEMU {c.t_qemu:.0f} s)")
    for p in problems:
        print(f"wcet: FAIL {p}")
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
