#!/usr/bin/env python3
"""Velocity-aided wave-filter gains (D-NAV-14) designed for a scenario and tried over many seas (docs/nav.md
"Velocity aiding").

    nav_vel_design.py [SCENARIO] [--dofs 012] [--T-b S] [--drive X] [--seeds 41-60] [--set KEY=VALUE ...] [--jobs 2]
                      [--no-survey]

A velocity sensor on the hull (a Doppler log) measures the LF velocity under the first-order wave velocity. dp_nav
takes it as a second measurement of the aided DOFs (`[config.nav] vel_aid`): their wave model carries a third
state, the coloured drive of the wave motion, so that the wave velocity is a state combination, and per-sample
gains L_p_* (position or heading innovation) and L_v_* (velocity innovation) correct the six states
(xi1, xi2, xi3, eta, nu, b). This tool designs those gains for the scenario:

- the world of each DOF is tools/nav_bound.py's fit (its ideal-sensor run at --fit-seed, with the aiding off: the
  load per unit mass as a Gauss-Markov process, the wave motion's std, the damping), with two changes: the wave
  model is driven by the coloured state xi3' = -a xi3 + w (a = --drive x omega0), scaled so that the wave motion
  has the fitted std; and the load's correlation time is --T-b, which is also the DOF's bias time T_b_s (dp_nav's
  b leaks with it);
- the measurements are the scenario's sensors: position (or heading) every n_p periods with its noise, the
  velocity every n_v periods with its noise (the velocity sensor must be on in the scenario, or given with
  `--set sensors.vel.enabled=true ...`);
- the gains are those of the periodic Kalman filter over one cycle of lcm(n_p, n_v) periods (the velocity
  corrected first, then the position, as dp_nav does), each averaged over the cycle's samples of its kind: a fixed
  per-sample gain, as dp_nav applies it.

Prints the design as `[config.nav]` keys (a scenario file's block), and unless --no-survey runs the scenario over
the seeds twice: as configured, and with the design (and the velocity sensor) on. Each design is checked by
dp_nav_check on the way in (the run refuses a loop that is not stable).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sl

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nav_bound as nb  # noqa: E402
import nav_gain_trial as ngt  # noqa: E402
from holdfast_sil import scenario as scnmod  # noqa: E402

#: state indices of the aided DOF's model (dp_nav.h, D-NAV-14)
XI1, XI2, XI3, ETA, NU, ACC = range(6)
#: gain components, in the order of the config keys' suffixes
PARTS = ("xi1", "xi2", "xi3", "eta", "nu", "b")


def model(m: nb.DofModel, a: float, T_b: float) -> tuple[np.ndarray, np.ndarray]:
    """(F, Q) of one period for x = (xi1, xi2, xi3, eta, nu, a) (nav_bound.van_loan)."""
    n = 6
    A = np.zeros((n, n))
    A[XI1, XI2] = 1.0
    A[XI2, XI1] = -m.w0 ** 2
    A[XI2, XI2] = -2.0 * m.lam * m.w0
    A[XI2, XI3] = 1.0
    A[XI3, XI3] = -a
    A[ETA, NU] = 1.0
    A[NU, NU] = -m.d_m
    A[NU, ACC] = 1.0
    A[ACC, ACC] = -1.0 / T_b
    Qc = np.zeros((n, n))
    # the drive's intensity so that the stationary std of xi2 (the wave motion) is the fitted one
    Qc[XI3, XI3] = 1.0
    Pw = sl.solve_continuous_lyapunov(A[:3, :3], -Qc[:3, :3])
    Qc[XI3, XI3] = m.sigma_wf ** 2 / Pw[1, 1]
    Qc[ACC, ACC] = 2.0 * m.sigma_a ** 2 / T_b
    return nb.van_loan(A, Qc, m.dt)


def c_pos() -> np.ndarray:
    c = np.zeros(6)
    c[XI2] = c[ETA] = 1.0
    return c


def c_vel(m: nb.DofModel) -> np.ndarray:
    """The velocity sensor sees nu + v_wf, v_wf = -w0^2 xi1 - 2 lam w0 xi2 + xi3 (dp_nav.h)."""
    c = np.zeros(6)
    c[XI1] = -m.w0 ** 2
    c[XI2] = -2.0 * m.lam * m.w0
    c[XI3] = 1.0
    c[NU] = 1.0
    return c


def periodic_gains(F: np.ndarray, Q: np.ndarray, Cp: np.ndarray, Rp: float, n_p: int, Cv: np.ndarray, Rv: float,
                   n_v: int, cycles: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """The periodic Kalman filter's gains over its cycle (velocity first, then position), each kind's averaged over
    its samples in the last cycle."""
    L = n_p * n_v // math.gcd(n_p, n_v)
    P = np.eye(F.shape[0])
    Kp: list[np.ndarray] = []
    Kv: list[np.ndarray] = []
    eye = np.eye(F.shape[0])
    for it in range(cycles):
        last = it == cycles - 1
        for k in range(L):
            for C, R, n, out in ((Cv, Rv, n_v, Kv), (Cp, Rp, n_p, Kp)):
                if k % n == 0:
                    K = P @ C / (C @ P @ C + R)
                    IK = eye - np.outer(K, C)
                    P = IK @ P @ IK.T + np.outer(K, K) * R
                    if last:
                        out.append(K)
            P = F @ P @ F.T + Q
    return np.mean(Kp, axis=0), np.mean(Kv, axis=0)


def fit(name: str, seed: int | None, sets: dict[str, Any] | None = None) -> dict[str, Any]:
    """nav_bound's fit of the scenario's world, with the aiding off in its ideal-sensor run (so that the fit, and the
    design, do not depend on the gains the scenario file carries)."""
    return nb.fit_world(name, seed, {**(sets or {}), "config.nav.vel_aid": 0})


def design(world: dict[str, Any], scn: scnmod.Scenario, dofs: tuple[int, ...], T_b: float | tuple[float, ...],
           drive: float) -> dict[str, Any]:
    """`config.nav.*` overrides that aid the DOFs with the design (the other DOFs keep theirs)."""
    vel = scn.sensors.vel
    if not vel.enabled:
        raise SystemExit(f"{scn.name}: sensors.vel.enabled is false: give the velocity sensor with --set")
    n_v = max(1, int(round(1.0 / (vel.rate_hz * scn.dt_s))))
    nav = world["nav"]
    keys = {f"L_{k}_{p}": [0.0, 0.0, 0.0] for k in ("p", "v") for p in PARTS}
    T_b_s = [float(x) for x in nav.get("T_b_s", [1000.0] * 3)]
    drive_rad_s = [1.0, 1.0, 1.0]
    mask = 0
    tb = tuple(T_b) if isinstance(T_b, tuple) else (T_b, T_b, T_b)
    for i in dofs:
        m = world["models"][i]
        a = drive * m.w0
        F, Q = model(m, a, tb[i])
        Rv = (vel.noise_m_s if i < 2 else math.radians(vel.noise_deg_s)) ** 2
        Lp, Lv = periodic_gains(F, Q, c_pos(), m.sigma_r ** 2, m.n_per, c_vel(m), max(Rv, 1e-12), n_v)
        for j, p in enumerate(PARTS):
            keys[f"L_p_{p}"][i] = float(Lp[j])
            keys[f"L_v_{p}"][i] = float(Lv[j])
        T_b_s[i] = tb[i]
        drive_rad_s[i] = a
        mask |= 1 << i
    return {"config.nav.vel_aid": mask, "config.nav.vel_drive_rad_s": drive_rad_s, "config.nav.T_b_s": T_b_s,
            **{f"config.nav.{k}": v for k, v in keys.items()}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="seagoing-hs25-est-dvl")
    ap.add_argument("--dofs", default="012", help="DOFs aided: digits of 0 (north), 1 (east), 2 (yaw)")
    ap.add_argument("--T-b", dest="T_b", default="1000,1000,200",
                    help="the design's load correlation time and the aided DOFs' bias time T_b_s, s: one value or "
                         "three (north, east, yaw; default 1000,1000,200)")
    ap.add_argument("--drive", type=float, default=2.0, help="the wave drive's pole, in units of omega0 (default 2)")
    ap.add_argument("--seeds", type=ngt._seeds, default=ngt._seeds("41-60"), help="N or N-M (default 41-60)")
    ap.add_argument("--fit-seed", type=int, default=None, help="the seed of the fit (default: the scenario's)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario key (TOML value) for the fit and every run")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-survey", action="store_true", help="print the design only")
    a = ap.parse_args(argv)
    if not a.dofs or any(c not in "012" for c in a.dofs) or len(set(a.dofs)) != len(a.dofs):
        ap.error(f"--dofs {a.dofs!r}: digits of 0, 1, 2, each at most once")
    try:
        tb = tuple(float(x) for x in a.T_b.split(","))
    except ValueError:
        ap.error(f"--T-b {a.T_b!r}: one or three numbers")
    if len(tb) == 1:
        tb = tb * 3
    if len(tb) != 3:
        ap.error(f"--T-b {a.T_b!r}: one or three numbers")
    for name, v in [("--T-b", x) for x in tb] + [("--drive", a.drive)]:
        if not (math.isfinite(v) and v > 0.0):
            ap.error(f"{name} {v}: a positive number")
    sets = nb.parse_sets(ap, a.sets)
    world = nb.fit_world_cli(ap, a.scenario, a.fit_seed, {**sets, "config.nav.vel_aid": 0})
    scn = scnmod.load_scenario(a.scenario, {**sets, **({"seed": a.fit_seed} if a.fit_seed is not None else {})})
    over = design(world, scn, tuple(int(c) for c in a.dofs), tb, a.drive)
    print(f"velocity-aided design: {world['scenario']} (fit at seed {world['seed']}), DOFs {a.dofs}, T_b "
          f"{'/'.join(f'{x:g}' for x in tb)} s, "
          f"drive {a.drive:g} omega0" + (f", --set {' '.join(a.sets)}" if a.sets else ""))
    print("  as [config.nav] keys:\n    " + ngt.toml_lines(over).replace("\n", "\n    "))
    if a.no_survey:
        return 0
    off = {"config.nav.vel_aid": 0}
    for label, extra in (("not aided", off), (f"aided, DOF {a.dofs}", over)):
        s = ngt.summary(ngt.survey(a.scenario, a.seeds, {**sets, **extra}, a.jobs))
        print(f"{label:18s} footprint p95 median {s['footprint_median']:.2f} max {s['footprint_max']:.2f} m | "
              f"heading p95 median {s['heading_median']:.3f} p90 {s['heading_p90']:.2f} max "
              f"{s['heading_max']:.2f} deg | estimate p95 median {s['est_m_median']:.3f} m {s['est_deg_median']:.3f}"
              f" deg | azimuths {s['az_median']:.0f} deg/h | power {s['power_median']:.0f} kW")
    return 0


if __name__ == "__main__":
    sys.exit(main())
