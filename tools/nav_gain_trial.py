#!/usr/bin/env python3
"""Kalman-designed estimator gains tried in the SIL over many seas (docs/nav.md "Kalman gains in yaw").

    nav_gain_trial.py [SCENARIO] [--dofs 2] [--T-a S] [--seeds 41-90] [--set KEY=VALUE ...] [--jobs 2]

dp_nav's default gains are Fossen and Strand's passive family: K11, K12, K2 from (lambda, zeta_n, omega_c),
K3 = m k3, K4 = m k4, with the passivity ordering 1/T_b < k3/k4 < omega0 < omega_c. The optimal gains of the at-sea
bound's model (tools/nav_bound.py: the steady-state Kalman filter at the sensor's rate) are outside that family;
dp_nav takes them as explicit gains (dp_nav.h, `[config.nav] explicit_gains`, K11, K12, K2: per-sample gains,
injected with h = dt, checked by the stability of the whole linearised error loop). This tool designs them for the
chosen DOFs, prints them as `[config.nav]` keys, and runs the scenario over the seeds twice: as configured, and
with those keys set (`--set config.nav...`, as a scenario file would set them).

The design is nav_bound's: its model of each DOF fitted to the scenario's ideal-sensor run (at --fit-seed), and the
Kalman gain L of the filter that corrects once per measurement. --T-a replaces the fitted load correlation time,
which is also the bias time T_b of the design. dp_nav's units: K11, K12, K2 = L / dt; k3 = L_a / dt and
k4 = L_nu / dt per unit mass (K3 = m k3, K4 = m k4, dp_nav.h's mass scale m); T_b_s = T_a.

Prints, per column (configured gains, Kalman gains): footprint and heading p95 medians and maxima over the seeds,
the LF estimate error p95 medians, azimuth travel and power medians, and the seeds whose heading p95 passes 0.8
and 2 deg.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nav_bound as nb  # noqa: E402
from holdfast_sil import metrics, runner  # noqa: E402

#: the [config.nav] keys of a design, per DOF
KEYS = ("K11", "K12", "K2", "k3", "k4", "T_b_s")


def kalman_design(world: dict[str, Any], dofs: tuple[int, ...], T_a: float | None = None
                  ) -> dict[int, dict[str, float]]:
    """The explicit-gain keys (KEYS) of the Kalman gain of each DOF's fitted model."""
    out = {}
    for i in dofs:
        m = world["models"][i]
        if T_a is not None:
            m = dataclasses.replace(m, T_a=T_a)
        F, _, Q = nb.discrete(m, with_thrust=False)
        out[i] = keys_of_gain(nb.kalman_gain(m, F, Q), m)
    return out


def keys_of_gain(L: np.ndarray, m: nb.DofModel) -> dict[str, float]:
    """A per-measurement gain over (xi1, xi2, eta, nu, a) as dp_nav's explicit, per-sample gains (h = dt)."""
    return {"K11": L[nb.XI1] / m.dt, "K12": L[nb.XI2] / m.dt, "K2": L[nb.ETA] / m.dt, "k3": L[nb.ACC] / m.dt,
            "k4": L[nb.NU] / m.dt, "T_b_s": m.T_a}


def overrides(nav: dict[str, Any], design: dict[int, dict[str, float]]) -> dict[str, Any]:
    """Scenario overrides (`config.nav.*`) that give the design's DOFs their explicit gains, the others theirs."""
    vals = {k: [float(v) for v in nav.get(k, [0.0, 0.0, 0.0])] for k in KEYS}
    mask = int(nav.get("explicit_gains", 0))
    for i, d in design.items():
        mask |= 1 << i
        for k in KEYS:
            vals[k][i] = d[k]
    return {"config.nav.explicit_gains": mask, **{f"config.nav.{k}": v for k, v in vals.items()}}


def toml_lines(over: dict[str, Any]) -> str:
    return "\n".join(f"{k.removeprefix('config.nav.')} = " +
                     (f"[{', '.join(f'{x:.6g}' for x in v)}]" if isinstance(v, list) else str(v))
                     for k, v in over.items())


def survey(name: str, seeds: list[int], sets: dict[str, Any], jobs: int) -> list[dict[str, Any]]:
    res = runner.run_many([(name, {**sets, "seed": s}) for s in seeds], n_jobs=jobs, progress=False)
    rows = []
    for r in res:
        m = metrics.at_sea_of(r)
        rows.append({"seed": r.scenario.seed, "footprint": m["footprint_p95_m"], "heading": m["heading_p95_deg"],
                     "est": m.get("estimate_err_p95") or [math.nan, math.nan], "power": m["power_total_kW"],
                     "az": float(np.mean(m["azimuth_travel_deg_h"]))})
    return rows


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    f = np.array([r["footprint"] for r in rows])
    h = np.array([r["heading"] for r in rows])
    e = np.array([r["est"] for r in rows], float)
    return {"footprint_median": float(np.median(f)), "footprint_max": float(f.max()),
            "heading_median": float(np.median(h)), "heading_p90": float(np.percentile(h, 90)),
            "heading_max": float(h.max()), "est_m_median": float(np.median(e[:, 0])),
            "est_deg_median": float(np.median(e[:, 1])), "az_median": float(np.median([r["az"] for r in rows])),
            "power_median": float(np.median([r["power"] for r in rows])),
            "over_0p8": [r["seed"] for r in rows if r["heading"] > 0.8],
            "over_2": [r["seed"] for r in rows if r["heading"] > 2.0]}


def _seeds(text: str) -> list[int]:
    lo, sep, hi = text.partition("-")
    try:
        seeds = list(range(int(lo), int(hi) + 1)) if sep else [int(lo)]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected N or N-M") from None
    if not seeds:
        raise argparse.ArgumentTypeError(f"{text!r}: an empty range")
    return seeds


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="seagoing-hs25-est-pid")
    ap.add_argument("--dofs", default="2", help="DOFs given Kalman gains: digits of 0 (north), 1 (east), 2 (yaw)")
    ap.add_argument("--T-a", dest="T_a", type=float, default=None,
                    help="the design's load (and bias) correlation time of those DOFs, s (default: the fit's)")
    ap.add_argument("--seeds", type=_seeds, default=_seeds("41-90"), help="N or N-M (default 41-90)")
    ap.add_argument("--fit-seed", type=int, default=None, help="the seed of the fit (default: the scenario's)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario key (TOML value) for the fit and every run")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    if not a.dofs or any(c not in "012" for c in a.dofs) or len(set(a.dofs)) != len(a.dofs):
        ap.error(f"--dofs {a.dofs!r}: digits of 0, 1, 2, each at most once")
    if a.T_a is not None and not (math.isfinite(a.T_a) and a.T_a > 0.0):
        ap.error(f"--T-a {a.T_a}: a positive time, s")
    sets = nb.parse_sets(ap, a.sets)
    world = nb.fit_world_cli(ap, a.scenario, a.fit_seed, sets)
    design = kalman_design(world, tuple(int(c) for c in a.dofs), a.T_a)
    over = overrides(world["nav"], design)
    print(f"gain trial: {world['scenario']} (fit at seed {world['seed']}), seeds {a.seeds[0]}-{a.seeds[-1]}"
          + (f", --set {' '.join(a.sets)}" if a.sets else ""))
    print("  Kalman design as [config.nav] keys:\n    " + toml_lines(over).replace("\n", "\n    "))
    for label, extra in (("configured gains", {}), (f"Kalman gains, DOF {a.dofs}", over)):
        s = summary(survey(a.scenario, a.seeds, {**sets, **extra}, a.jobs))
        print(f"{label:22s} footprint p95 median {s['footprint_median']:.2f} max {s['footprint_max']:.2f} m | "
              f"heading p95 median {s['heading_median']:.3f} p90 {s['heading_p90']:.2f} max "
              f"{s['heading_max']:.2f} deg | estimate p95 median {s['est_m_median']:.3f} m {s['est_deg_median']:.3f}"
              f" deg | azimuths {s['az_median']:.0f} deg/h | power {s['power_median']:.0f} kW")
        print(f"{'':22s} seeds over 0.8 deg: {s['over_0p8'] or 'none'}; over 2 deg: {s['over_2'] or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
