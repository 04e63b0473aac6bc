#!/usr/bin/env python3
"""What any linear DP controller can reach on a scenario's sensors in its sea (docs/nav.md "The at-sea bound").

    nav_bound.py [SCENARIO] [--set KEY=VALUE ...] [--seed N] [--steps N] [--json OUT]

`--set` overrides the scenario as `holdfast-sil run --set` does, e.g. `--set sensors.gnss.bias_sigma_m=0.02` asks
what a better position reference would buy.

The seagoing goals of holdfast (0.5 m, 0.5 deg) are asked of a ship that sees its position through a 1 Hz GNSS
and its heading through a gyro, in a sea whose first-order motion the thrusters must not follow. This tool asks
what is possible at all with those measurements. It fits a linear model per degree of freedom to the scenario's
own world, then answers on that model with the optimal linear estimator and controller (LQG).

The world fitted, from one run of the scenario with ideal sensors (its reference column):
    load per unit mass a = d / m (body axes, mean removed): a first-order Gauss-Markov process of the run's std and
        1/e correlation time;
    first-order wave motion: the estimator's own wave model (omega0, lambda of [config.nav]) driven to the run's
        wave-motion std;
    thrust: a first-order lag T_f ([thrusters] T_f_s) on the commanded force.

Per DOF, x = [xi1, xi2, eta, nu, a_hat, f] (f: the thrust per unit mass), with
    xi1' = xi2,  xi2' = -w0^2 xi1 - 2 lam w0 xi2 + w_w,   eta' = nu,   nu' = -(D/m) nu + a + f,
    a' = -a / T_a + w_a,   f' = (u - f) / T_f,            y = eta + xi2 + v   (every n periods).

What it prints, per DOF group (position: the estimate and thrust figures of the north axis, the footprint of
north and east, each with its own fit; heading):
1. The error std of the LF estimate (eta, nu) for the optimal estimator: a Kalman filter at the sensor's rate,
   steady state. Beside it the same figure for the scenario's passive gains (dp_nav's, at the injection step h that
   dp_nav uses), as a check of the model against the SIL's measured estimate error.
2. The LQG frontier: for a range of control weights rho (cost E[eta^2 + rho u^2]), the 95th percentile of the
   footprint (position: radius of north and east; heading: |psi|), and the std and rate std of the actual thrust,
   by a Monte-Carlo run of the linear model under the Kalman filter and the LQR. Beside it is the same controller
   on the full state, measured exactly: the paper's world.

The model leaves out what makes the SIL harder: the GNSS latency, azimuth turning, thrust rate limits and the
coupling between the axes. The load's spectrum is fitted by two numbers only (its std and correlation time); the
model's estimate errors match the SIL's (tests/python/test_nav_bound.py). So, up to that fit, each frontier is
optimistic: no controller on these sensors, in this sea, does better than the frontier at the same thrust
activity.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sl

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sil"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "ref"))
import nav_ref  # noqa: E402
from holdfast_sil import scenario as scnmod  # noqa: E402
from holdfast_sil import sim  # noqa: E402

#: state indices of the per-DOF model
XI1, XI2, ETA, NU, ACC, THR = range(6)
#: control weights of the frontier (cost E[eta^2 + rho u^2], u per unit mass): from stiff to soft
RHO = (3e1, 1e2, 3e2, 1e3, 3e3, 1e4)


@dataclass(frozen=True)
class DofModel:
    """One degree of freedom's linear world (per unit mass or inertia)."""

    w0: float          # wave model peak, rad/s
    lam: float         # wave model damping
    sigma_wf: float    # first-order wave motion std (m or rad)
    T_a: float         # load correlation time, s
    sigma_a: float     # load std per unit mass (m/s^2 or rad/s^2)
    d_m: float         # linear damping over mass, 1/s
    T_f: float         # thrust lag, s
    sigma_r: float     # measurement noise std (m or rad)
    n_per: int         # control periods per measurement
    bias_sigma: float  # measurement bias std (Gauss-Markov; m or rad)
    bias_tau: float    # its correlation time, s
    dt: float          # control period, s


def discrete(m: DofModel, with_thrust: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F, G, Q): x+ = F x + G u + w, cov(w) = Q over one control period, by Van Loan's method (exact for the
    continuous model with a zero-order hold on u). Without thrust: the 5-state estimator model."""
    n = 6 if with_thrust else 5
    A = np.zeros((n, n))
    A[XI1, XI2] = 1.0
    A[XI2, XI1] = -m.w0 ** 2
    A[XI2, XI2] = -2.0 * m.lam * m.w0
    A[ETA, NU] = 1.0
    A[NU, NU] = -m.d_m
    A[NU, ACC] = 1.0
    A[ACC, ACC] = -1.0 / m.T_a
    B = np.zeros((n, 1))
    if with_thrust:
        A[NU, THR] = 1.0
        A[THR, THR] = -1.0 / m.T_f
        B[THR, 0] = 1.0 / m.T_f
    Qc = np.zeros((n, n))
    # xi2 is the wave motion itself (y = eta + xi2; xi1 its integral): the stationary variance of the derivative of
    # a second-order system x'' + 2 lam w0 x' + w0^2 x = w of intensity q is q / (4 lam w0)
    Qc[XI2, XI2] = 4.0 * m.lam * m.w0 * m.sigma_wf ** 2        # stationary std of xi2 = sigma_wf
    Qc[ACC, ACC] = 2.0 * m.sigma_a ** 2 / m.T_a                  # stationary std of a = sigma_a
    F, Q = van_loan(A, Qc, m.dt)
    AB = np.zeros((n + 1, n + 1))
    AB[:n, :n] = A
    AB[:n, n:] = B
    G = sl.expm(AB * m.dt)[:n, n:]
    return F, G, Q


def van_loan(A: np.ndarray, Qc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(F, Q) of x' = A x + w, cov(w) = Qc delta(t), over dt: F = expm(A dt) and the integrated process noise, by
    Van Loan's method."""
    n = A.shape[0]
    V = np.zeros((2 * n, 2 * n))
    V[:n, :n] = -A
    V[:n, n:] = Qc
    V[n:, n:] = A.T
    E = sl.expm(V * dt)
    F = E[n:, n:].T
    Q = F @ E[:n, n:]
    return F, 0.5 * (Q + Q.T)


def measurement(n: int) -> np.ndarray:
    C = np.zeros((1, n))
    C[0, ETA] = 1.0
    C[0, XI2] = 1.0
    return C


def lifted(F: np.ndarray, Q: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The transition and process noise over k periods."""
    Fk = np.eye(F.shape[0])
    Qk = np.zeros_like(Q)
    for _ in range(k):
        Qk = F @ Qk @ F.T + Q
        Fk = F @ Fk
    return Fk, Qk


def kalman_gain(m: DofModel, F: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Steady-state gain of the Kalman filter that corrects once per measurement (every n_per periods)."""
    n = F.shape[0]
    C = measurement(n)
    Fk, Qk = lifted(F, Q, m.n_per)
    R = np.array([[m.sigma_r ** 2]])
    P = sl.solve_discrete_are(Fk.T, C.T, Qk + 1e-30 * np.eye(n), R)
    return (P @ C.T / (C @ P @ C.T + R)).ravel()


def estimator_error(m: DofModel, F: np.ndarray, Q: np.ndarray, L: np.ndarray) -> np.ndarray | None:
    """Error covariance, averaged over the measurement interval, of the estimator x^ += L (y - C x^) at each
    measurement and x^+ = F x^ between (measurement noise white, bias left out). None: the gain is unstable."""
    n = F.shape[0]
    C = measurement(n)
    Fk, Qk = lifted(F, Q, m.n_per)
    IK = np.eye(n) - np.outer(L, C)
    Gc = Fk @ IK
    if max(abs(np.linalg.eigvals(Gc))) >= 1.0:
        return None
    r2 = m.sigma_r ** 2
    P = sl.solve_discrete_lyapunov(Gc, Fk @ np.outer(L, L) @ Fk.T * r2 + Qk)   # prior, at a measurement
    X = IK @ P @ IK.T + np.outer(L, L) * r2                                      # posterior
    acc = np.zeros_like(X)
    for _ in range(m.n_per):
        acc += X
        X = F @ X @ F.T + Q
    return acc / m.n_per


def passive_gain(nav: dict[str, Any], i: int, dt: float, n_per: int, M: np.ndarray, D: np.ndarray) -> np.ndarray:
    """dp_nav's passive gains for DOF i as a per-measurement gain: x += h K y~, h = min(n, n_corr_max) dt
    (docs/nav.md "Model and equations"). The gains are those of the numpy reference of dp_nav
    (tests/ref/nav_ref.py, whose vectors the C build is held to); K3, K4 per unit mass, the model's own scaling."""
    ref = nav_ref.Nav(cfg=nav, M=np.asarray(M, float), D=np.asarray(D, float), dt=dt)
    mh = 0.5 * (ref.M[0, 0] + ref.M[1, 1])
    m = (mh, mh, ref.M[2, 2])[i]
    h = min(n_per, ref.n_corr) * dt
    return h * np.array([ref.K11[i], ref.K12[i], ref.K2[i], ref.K4[i] / m, ref.K3[i] / m])


def lqr_gain(F: np.ndarray, G: np.ndarray, rho: float) -> np.ndarray:
    """u = -K x minimising E[eta^2 + rho u^2] (the wave states carry no weight: they are not controlled)."""
    n = F.shape[0]
    W = np.zeros((n, n))
    W[ETA, ETA] = 1.0
    W += 1e-12 * np.eye(n)
    P = sl.solve_discrete_are(F, G, W, np.array([[rho]]))
    return np.linalg.solve(rho + G.T @ P @ G, G.T @ P @ F)


def frontier_point(models: list[DofModel], rho: float, steps: int, seed: int, full: bool,
                   mass: float) -> dict[str, float]:
    """Monte-Carlo run of the linear model under LQR + Kalman filter (or LQR on the exact state, full=True), one
    independent axis per model (north and east, each with its own fit; or yaw alone), the same weight rho: p95 of
    |eta| (one axis) or of the radius (two), and the std and rate std of the first axis's actual thrust (mass:
    that axis's)."""
    rng = np.random.default_rng(seed)
    ys = []
    fs = []
    for m in models:
        F, G, Q = discrete(m)
        n = F.shape[0]
        K = lqr_gain(F, G, rho).ravel()
        Qk = Q.copy()
        Qk[THR, THR] += 1e-30                 # the thrust state is known to the filter (tau_T, D-CTRL-1)
        L = kalman_gain(m, F, Qk)
        Lq = np.linalg.cholesky(Q[:5, :5] + 1e-30 * np.eye(5))
        g = G[:, 0]
        ab = math.exp(-m.dt * m.n_per / m.bias_tau) if m.bias_sigma > 0.0 else 0.0
        skip = min(steps // 5, 2000)
        x = np.zeros(n)
        xh = np.zeros(n)
        bias = m.bias_sigma * rng.standard_normal()
        eta = np.empty(steps)
        f = np.empty(steps)
        w = rng.standard_normal((steps, 5)) @ Lq.T
        v = m.sigma_r * rng.standard_normal(steps)
        wb = rng.standard_normal(steps)
        for k in range(steps):
            if k % m.n_per == 0:
                bias = ab * bias + m.bias_sigma * math.sqrt(1.0 - ab * ab) * wb[k]
                y = x[XI2] + x[ETA] + bias + v[k]
                xh = xh + L * (y - (xh[XI2] + xh[ETA]))
            u = -float(K @ (x if full else xh))
            x = F @ x + g * u
            x[:5] += w[k]
            xh = F @ xh + g * u
            eta[k] = x[ETA]
            f[k] = x[THR]
        ys.append(eta[skip:])
        fs.append(f[skip:])
    e = np.sqrt(np.sum(np.square(ys), axis=0))
    f0 = fs[0] * mass
    return {"rho": rho, "p95": float(np.percentile(e, 95)), "thrust_std": float(np.std(f0)),
            "thrust_rate_std": float(np.std(np.diff(f0)) / models[0].dt)}


def fit_world(name: str, seed: int | None, sets: dict[str, Any] | None = None) -> dict[str, Any]:
    """The scenario's world per DOF, from its ideal-sensor reference run (load and wave motion), its sensors and
    its estimator configuration; sets: dotted scenario overrides."""
    over: dict[str, Any] = dict(sets or {})
    if seed is not None:
        over["seed"] = seed
    scn = scnmod.load_scenario(name, over)
    ref = scnmod.load_scenario(name, {**over, "sensors.ideal": True})
    if scn.sensors.ideal:
        raise scnmod.ScenarioError(f"{name}: ideal sensors (the bound is for realistic ones: sensors.ideal = false)")
    res = sim.run(ref)
    w = res.t >= scn.metrics_from_s - 1e-9
    M = np.asarray(scn.ctrl_cfg["model"]["M"], float)
    D = np.asarray(scn.ctrl_cfg["model"]["D"], float)
    mass = np.diag(M)
    acc = res.d[w] / mass
    acc = acc - acc.mean(axis=0)
    dt = scn.dt_s
    T_a = []
    for i in range(3):
        a = acc[:, i]
        r = np.correlate(a, a, "full")[len(a) - 1:]
        r = r / r[0]
        T_a.append(max(dt, float(np.argmax(r < math.exp(-1.0))) * dt))
    # without first-order waves the wave model is kept (it is the estimator's) and driven to 1 um / 1 urad
    wf = res.eta_wf[w] if res.eta_wf is not None else np.zeros((int(np.count_nonzero(w)), 3))
    nav = scn.ctrl_cfg["nav"]
    g, y = scn.sensors.gnss, scn.sensors.gyro
    T_f = float(scn.raw.get("thrusters", {}).get("T_f_s", 1.0))
    models = []
    for i in range(3):
        pos = i < 2
        models.append(DofModel(
            w0=float(nav["omega0_rad_s"][i]), lam=float(nav["lambda"][i]),
            sigma_wf=max(1e-6, float(np.std(wf[:, i]))),
            T_a=T_a[i], sigma_a=float(np.std(acc[:, i])), d_m=float(D[i, i] / M[i, i]), T_f=T_f,
            sigma_r=g.noise_m if pos else math.radians(y.noise_deg),
            n_per=int(round(1.0 / ((g.rate_hz if pos else y.rate_hz) * dt))),
            bias_sigma=g.bias_sigma_m if pos else math.radians(y.bias_sigma_deg),
            bias_tau=g.bias_tau_s if pos else y.bias_tau_s, dt=dt))
    return {"scenario": scn.name, "seed": scn.seed, "models": models, "mass": mass, "nav": nav, "M": M, "D": D}


def analyse(world: dict[str, Any], steps: int, seed: int, rhos: tuple[float, ...] = RHO) -> dict[str, Any]:
    out: dict[str, Any] = {"scenario": world["scenario"], "seed": world["seed"], "dof": {}}
    for i, name in ((0, "surge/north"), (2, "yaw")):
        m = world["models"][i]
        F, _, Q = discrete(m, with_thrust=False)
        Lk = kalman_gain(m, F, Q)
        Lp = passive_gain(world["nav"], i, m.dt, m.n_per, world["M"], world["D"])
        Pk = estimator_error(m, F, Q, Lk)
        Pp = estimator_error(m, F, Q, Lp)
        assert Pk is not None
        axes = world["models"][:2] if i < 2 else [m]
        fr = [frontier_point(axes, r, steps, seed, False, world["mass"][i]) for r in rhos]
        ff = [frontier_point(axes, r, steps, seed, True, world["mass"][i]) for r in rhos]
        out["dof"][name] = {
            "model": m.__dict__,
            "kalman_gain": Lk.tolist(), "passive_gain": Lp.tolist(),
            "eta_err_std": {"kalman": math.sqrt(Pk[ETA, ETA]),
                            "passive": None if Pp is None else math.sqrt(Pp[ETA, ETA])},
            "nu_err_std": {"kalman": math.sqrt(Pk[NU, NU]),
                           "passive": None if Pp is None else math.sqrt(Pp[NU, NU])},
            "frontier_sensors": fr, "frontier_full_state": ff}
    return out


def _fmt(out: dict[str, Any]) -> str:
    lines = [f"at-sea bound: {out['scenario']} (seed {out['seed']}), linear model fitted to its ideal-sensor run"]
    for name, r in out["dof"].items():
        m = r["model"]
        yaw = name == "yaw"
        u = "deg" if yaw else "m"
        s = math.degrees if yaw else (lambda v: v)
        lines.append(f"\n{name}: load std {m['sigma_a']:.3g} /s^2 per unit mass, 1/e time {m['T_a']:.1f} s; "
                     f"wave motion {s(m['sigma_wf']):.3f} {u} std at {m['w0']:.3f} rad/s; measurement "
                     f"{s(m['sigma_r']):.3f} {u} every {m['n_per']} periods, bias {s(m['bias_sigma']):.3f} {u}")
        for k in ("kalman", "passive"):
            e, v = r["eta_err_std"][k], r["nu_err_std"][k]
            if e is None:
                lines.append(f"  LF estimate error std, {k:7s}: unstable on this model")
            else:
                lines.append(f"  LF estimate error std, {k:7s}: eta {s(e):.4f} {u}, nu {s(v):.4f} {u}/s")
        unit_f = "kN m" if yaw else "kN"
        lines.append(f"  rho      | sensors: p95 ({u}), thrust std, rate std ({unit_f}, /s) | full state: the same")
        for a, b in zip(r["frontier_sensors"], r["frontier_full_state"], strict=True):
            lines.append(f"  {a['rho']:8.0e} | {s(a['p95']):7.3f} {a['thrust_std'] / 1e3:8.1f} "
                         f"{a['thrust_rate_std'] / 1e3:8.1f} | {s(b['p95']):7.3f} {b['thrust_std'] / 1e3:8.1f} "
                         f"{b['thrust_rate_std'] / 1e3:8.1f}")
    return "\n".join(lines)


def parse_sets(ap: argparse.ArgumentParser, items: list[str]) -> dict[str, Any]:
    """--set KEY=VALUE items parsed as holdfast-sil run does; a malformed item ends the program (ap.error, exit 2)."""
    sets: dict[str, Any] = {}
    for kv in items:
        key, sep, val = kv.partition("=")
        if not sep or not key:
            ap.error(f"--set {kv!r}: expected KEY=VALUE")
        sets[key] = scnmod.parse_value(val)
    return sets


def fit_world_cli(ap: argparse.ArgumentParser, name: str, seed: int | None, sets: dict[str, Any]) -> dict[str, Any]:
    """fit_world for a command line: a refused scenario ends the program through ap.error (exit 2)."""
    try:
        return fit_world(name, seed, sets)
    except scnmod.ScenarioError as exc:
        ap.error(str(exc))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="seagoing-hs25-est")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario key (TOML value), as holdfast-sil run --set")
    ap.add_argument("--seed", type=int, default=None, help="the scenario's seed for the fit (default: its own)")
    ap.add_argument("--steps", type=int, default=100000, help="Monte-Carlo control periods per axis and point")
    ap.add_argument("--mc-seed", type=int, default=1)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args(argv)
    world = fit_world_cli(ap, a.scenario, a.seed, parse_sets(ap, a.sets))
    out = analyse(world, a.steps, a.mc_seed)
    print(_fmt(out))
    if a.json is not None:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
