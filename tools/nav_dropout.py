#!/usr/bin/env python3
"""What a GNSS dropout itself costs the vessel, over many seas (docs/nav.md "A GNSS dropout's own cost").

    nav_dropout.py [SCENARIO ...] [--seeds 41-140] [--set KEY=VALUE ...] [--after 50] [--jobs 2]

The issue's goal "a 10 s dropout: position error stays under 1 m" cannot be read literally at sea: in Case 2's sea
the LF position error is above 1 m at some time of most runs without any dropout (footprint p95 about 1.5 m). So
each sea is run twice, with the scenario's dropout and with none, the same seed (the same waves, loads and sensor
noise, the runs are bit for bit equal up to the dropout), and the dropout's own cost is the largest distance
between the two ships' LF positions from the dropout's start to `--after` s after its end. Beside it: the growth
of the LF estimate's error over the dropout (its error at the first fix after the gap less its error at the last
fix before it) and the largest LF estimate step of one period in the 10 s after the gap, against the largest in
the 100 s before the dropout (what "no jump on recovery" asks).

Prints per scenario the median, 90th percentile and maximum over the seeds, and the fraction of seas whose cost
is under 1 m.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from typing import Any

import numpy as np
from holdfast_sil import runner

SCENARIOS = ("seagoing-hs25-dropout-est", "seagoing-hs25-dropout-est-pid")


def parse_seeds(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-", 1)
        return list(range(int(a), int(b) + 1))
    return list(range(41, 41 + int(text)))


def parse_sets(pairs: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for p in pairs:
        key, _, value = p.partition("=")
        if not _:
            raise SystemExit(f"--set {p}: KEY=VALUE expected")
        out[key.strip()] = tomllib.loads(f"v = {value}")["v"]
    return out


def cost_of(with_gap: Any, without: Any, after_s: float) -> dict[str, float]:
    """The dropout's own cost in one sea: the two runs of the same seed, with and without the dropout."""
    gaps = with_gap.scenario.sensors.gnss.dropouts
    if not gaps:
        raise SystemExit(f"{with_gap.scenario.name}: no GNSS dropout to measure ([sensors.gnss] dropouts)")
    t0, t1 = (float(x) for x in gaps[0])
    t = with_gap.t
    if not np.array_equal(t, without.t):
        raise SystemExit("the two runs have different time bases")
    before = t < t0
    same = bool(np.array_equal(with_gap.eta[before], without.eta[before]))
    sep = np.hypot(*(with_gap.eta[:, :2] - without.eta[:, :2]).T)
    win = (t >= t0) & (t <= t1 + after_s)
    eh = np.asarray(with_gap.out["eta_hat"])[:, :2]
    err = np.hypot(*(eh - with_gap.eta[:, :2]).T)
    fresh = (np.asarray(with_gap.info["inputs"]["meas_flags"], dtype=np.uint32) & 1) != 0
    i_last = int(np.nonzero(fresh & (t < t0))[0].max())
    i_back = int(np.nonzero(fresh & (t >= t1))[0].min())
    step = np.hypot(*np.diff(eh, axis=0).T)
    ts = t[1:]
    return {"cost_m": float(sep[win].max()), "identical_before": float(same),
            "est_growth_m": float(err[i_back] - err[i_last]),
            "step_after_m": float(step[(ts >= t1) & (ts < t1 + 10.0)].max()),
            "step_before_m": float(step[(ts >= t0 - 100.0) & (ts < t0)].max())}


def measure(name: str, seeds: list[int], sets: dict[str, Any], after_s: float, jobs: int) -> list[dict[str, float]]:
    jobs_list = [(name, {**sets, "seed": s}) for s in seeds]
    jobs_list += [(name, {**sets, "seed": s, "sensors.gnss.dropouts": []}) for s in seeds]
    res = runner.run_many(jobs_list, n_jobs=jobs, progress=False)
    n = len(seeds)
    return [cost_of(res[k], res[n + k], after_s) for k in range(n)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenarios", nargs="*", default=list(SCENARIOS))
    ap.add_argument("--seeds", default="41-140", help="N or N-M (default 41-140)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--after", type=float, default=50.0, help="s after the dropout's end that still count")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    seeds = parse_seeds(a.seeds)
    sets = parse_sets(a.sets)
    what = f" {sets}" if sets else ""
    print(f"GNSS dropout's own cost over seeds {seeds[0]}-{seeds[-1]} ({len(seeds)} seas){what}: largest LF "
          f"distance from the same sea without it, dropout start to {a.after:g} s after its end")
    print("| scenario | cost median / p90 / max (m) | seas under 1 m | estimate error growth median / max (m) "
          "| largest estimate step after / before (m) |")
    print("|---|---|---|---|---|")
    for name in a.scenarios:
        rows = measure(name, seeds, sets, a.after, a.jobs)
        if not all(r["identical_before"] for r in rows):
            print(f"{name}: the runs with and without the dropout differ before it; the cost is not the dropout's",
                  file=sys.stderr)
            return 1
        c = np.array([r["cost_m"] for r in rows])
        g = np.array([r["est_growth_m"] for r in rows])
        sa = max(r["step_after_m"] for r in rows)
        sb = max(r["step_before_m"] for r in rows)
        print(f"| {name} | {np.median(c):.2f} / {np.percentile(c, 90):.2f} / {c.max():.2f} | "
              f"{np.mean(c < 1.0) * 100:.0f} % | {np.median(g):.2f} / {g.max():.2f} | {sa:.3f} / {sb:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
