#!/usr/bin/env python3
"""Kalman-designed estimator gains tried in the SIL, over many seas (docs/nav.md "Kalman gains in yaw, on trial").

    nav_gain_trial.py [SCENARIO] [--dofs 2] [--T-a S] [--seeds 41-90] [--set KEY=VALUE ...] [--jobs 2]

dp_nav's gains are Fossen and Strand's passive family: K11, K12, K2 from (lambda, zeta_n, omega_c), K3 = m k3,
K4 = m k4, with the passivity ordering 1/T_b < k3/k4 < omega0 < omega_c. The optimal gains of the at-sea bound's
model (tools/nav_bound.py: the steady-state Kalman filter at the sensor's rate) are outside that family, so the core
cannot be configured with them. Before the core gets a mode for them, this tool asks whether they would pay: it
builds the controller as a scenario does, writes the Kalman gains of the chosen DOFs into the estimator's derived
coefficients (dp_nav_t K11, K12, K2, K3, K4 and beta = exp(-dt / T_a)) after dp_ctrl_init, and runs the scenario
over the seeds, beside the same seeds with the gains as configured.

The model and its gain are those of nav_bound (fit_world on the scenario's ideal-sensor run at --fit-seed, per DOF
its own fit); --T-a replaces the fitted load correlation time (the Kalman model's bias time) of the chosen DOFs.
A per-measurement gain L of the lifted filter (x += L y~) is dp_nav's Euler injection x += h K y~ with h = min(n,
n_corr_max) dt (nav_bound.passive_gain is the inverse map, tested both ways in tests/python/test_nav_bound.py).
The trial is an analysis, not a configuration: what it measures is what a core gain mode would have to reproduce.

Prints, per column (configured gains, Kalman gains): footprint and heading p95 medians and maxima over the seeds,
the LF estimate error p95 medians, azimuth travel and power medians, and the seeds whose heading p95 passes 0.8
and 2 deg.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import multiprocessing
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nav_bound as nb  # noqa: E402
from holdfast_sil import metrics, sim  # noqa: E402
from holdfast_sil import scenario as scnmod  # noqa: E402
from holdfast_sil.link import InProcessLink  # noqa: E402

#: dp_nav_t's derived coefficients, in the order of a gain tuple
COEFFS = ("K11", "K12", "K2", "K3", "K4", "beta")


def kalman_coeffs(world: dict[str, Any], dofs: tuple[int, ...], T_a: float | None = None
                  ) -> dict[int, tuple[float, ...]]:
    """dp_nav coefficients (K11, K12, K2, K3, K4, beta) of the Kalman gain of each DOF's fitted model."""
    nav = world["nav"]
    M = np.asarray(world["M"], float)
    mh = 0.5 * (M[0, 0] + M[1, 1])
    mass = (mh, mh, M[2, 2])   # dp_nav's rotation-invariant mass scale (dp_nav.h)
    out = {}
    for i in dofs:
        m = world["models"][i]
        if T_a is not None:
            m = dataclasses.replace(m, T_a=T_a)
        F, _, Q = nb.discrete(m, with_thrust=False)
        L = nb.kalman_gain(m, F, Q)
        out[i] = coeffs_of_gain(L, m, nav, mass[i])
    return out


def coeffs_of_gain(L: np.ndarray, m: nb.DofModel, nav: dict[str, Any], mass: float) -> tuple[float, ...]:
    """The inverse of nav_bound.passive_gain: a per-measurement gain over (xi1, xi2, eta, nu, a) as dp_nav's
    injection gains at its step h, K3 and K4 scaled by the DOF's mass, and beta of the model's bias time."""
    n_corr = int(round(float(nav["corr_dt_max_s"]) / m.dt))
    h = min(m.n_per, n_corr) * m.dt
    return (L[nb.XI1] / h, L[nb.XI2] / h, L[nb.ETA] / h, mass * L[nb.ACC] / h, mass * L[nb.NU] / h,
            math.exp(-m.dt / m.T_a))


def set_coeffs(link: InProcessLink, coeffs: dict[int, tuple[float, ...]]) -> None:
    """Write the coefficients into the initialised controller's estimator (WAVE_FILTER mode only)."""
    nav = link.state.nav
    if int(nav.mode) != 1:
        raise ValueError("the scenario's estimator is not in WAVE_FILTER mode ([controller] nav = 'wave_filter')")
    for i, values in coeffs.items():
        for name, v in zip(COEFFS, values, strict=True):
            getattr(nav, name)[i] = v


def run_one(job: tuple[str, dict[str, Any], dict[int, tuple[float, ...]] | None]) -> dict[str, Any]:
    name, sets, coeffs = job
    scn = scnmod.load_scenario(name, sets)
    link = InProcessLink(scn.ctrl_cfg, len(scn.specs))
    try:
        if coeffs:
            set_coeffs(link, coeffs)
        res = sim.run(scn, link=link)
    finally:
        link.close()
    m = metrics.at_sea_of(res)
    return {"seed": scn.seed, "footprint": m["footprint_p95_m"], "heading": m["heading_p95_deg"],
            "est": m.get("estimate_err_p95") or [math.nan, math.nan], "power": m["power_total_kW"],
            "az": float(np.mean(m["azimuth_travel_deg_h"]))}


def survey(name: str, seeds: list[int], sets: dict[str, Any], coeffs: dict[int, tuple[float, ...]] | None,
           jobs: int) -> list[dict[str, Any]]:
    work = [(name, {**sets, "seed": s}, coeffs) for s in seeds]
    if jobs <= 1:
        return [run_one(w) for w in work]
    with multiprocessing.get_context("spawn").Pool(jobs) as pool:
        return pool.map(run_one, work)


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
                    help="the Kalman model's bias (load) correlation time of those DOFs, s (default: the fit's)")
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
    world = nb.fit_world_cli(ap, a.scenario, a.fit_seed, a.sets)
    sets = {k: scnmod.parse_value(v) for k, _, v in (kv.partition("=") for kv in a.sets)}
    dofs = tuple(int(c) for c in a.dofs)
    coeffs = kalman_coeffs(world, dofs, a.T_a)
    print(f"gain trial: {world['scenario']} (fit at seed {world['seed']}), seeds {a.seeds[0]}-{a.seeds[-1]}"
          + (f", --set {' '.join(a.sets)}" if a.sets else ""))
    for i in dofs:
        print(f"  DOF {i} Kalman coefficients: " + ", ".join(f"{n} {v:.4g}" for n, v in zip(COEFFS, coeffs[i],
                                                                                            strict=True)))
    for label, c in (("configured gains", None), (f"Kalman gains, DOF {a.dofs}", coeffs)):
        s = summary(survey(a.scenario, a.seeds, sets, c, a.jobs))
        print(f"{label:22s} footprint p95 median {s['footprint_median']:.2f} max {s['footprint_max']:.2f} m | "
              f"heading p95 median {s['heading_median']:.3f} p90 {s['heading_p90']:.2f} max "
              f"{s['heading_max']:.2f} deg | estimate p95 median {s['est_m_median']:.3f} m {s['est_deg_median']:.3f}"
              f" deg | azimuths {s['az_median']:.0f} deg/h | power {s['power_median']:.0f} kW")
        print(f"{'':22s} seeds over 0.8 deg: {s['over_0p8'] or 'none'}; over 2 deg: {s['over_2'] or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
