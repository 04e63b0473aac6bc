"""Input sets for the WCET replay: the paper's scenarios (recorded from the SIL) and adversarial cases.

Every set is a ``Case``: records in the recording format (sil/holdfast_sil/record.py), the configuration they run
with, and for every STEP/PROBE record the episode and step it belongs to, so that the report can say which input
gave a maximum. Adversarial cases are built in closed loop with the host float32 core: the thrusters' feedback
of a step is the previous step's command (ideal thrusters), unless the case says otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from holdfast_sil import config as cfgmod
from holdfast_sil import record as rec
from holdfast_sil.link import load_core


@dataclass
class Case:
    name: str
    description: str
    n_thr: int
    cfg: bytes
    ctrl_cfg: dict[str, Any]
    records: np.ndarray
    episode: list[str] = field(default_factory=list)  # per STEP/PROBE record
    index: list[int] = field(default_factory=list)     # step within its episode

    @property
    def n_steps(self) -> int:
        return len(self.episode)


class CaseBuilder:
    """Build episodes step by step against the host float32 core (for closed-loop feedback)."""

    def __init__(self, name: str, description: str, ctrl_cfg: dict[str, Any]) -> None:
        self.name = name
        self.description = description
        self.ctrl_cfg = ctrl_cfg
        self.n_thr = int(ctrl_cfg["alloc"]["n_thr"])
        self.cfg = rec.cfg_bytes(ctrl_cfg)
        core = load_core("float")
        self.ffi, self.lib = core.ffi, core.lib
        self._cfg = self.ffi.new("dp_ctrl_cfg_t *")
        self.ffi.memmove(self._cfg, self.cfg, len(self.cfg))
        self._ctrl = self.ffi.new("dp_ctrl_t *")
        self._in = self.ffi.new("dp_ctrl_in_t *")
        self._out = self.ffi.new("dp_ctrl_out_t *")
        self.rows: list[np.ndarray] = []
        self.episode: list[str] = []
        self.index: list[int] = []
        self._ep = ""
        self._k = 0
        self.f_last = np.zeros(self.n_thr)
        self.a_last = np.zeros(self.n_thr)
        self.last_iter = 0

    def begin(self, episode: str) -> None:
        r = rec.new_records(1, self.n_thr, rec.KIND_INIT)
        self.rows.append(r)
        if self.lib.dp_ctrl_init(self._ctrl, self._cfg) != 0:
            raise RuntimeError("dp_ctrl_init refused the case's configuration")
        self._ep = episode
        self._k = 0
        self.f_last = np.zeros(self.n_thr)
        self.a_last = np.zeros(self.n_thr)

    def step(self, eta: Any, nu: Any, eta_d: Any = (0.0, 0.0, 0.0), f_fb: Any = None, alpha_fb: Any = None,
             mask: int | None = None, eta_d_dot: Any = (0.0, 0.0, 0.0), eta_d_ddot: Any = (0.0, 0.0, 0.0),
             probe: bool = False, meas: tuple[int, float, float] = (0, 0.0, 0.0)) -> int:
        """One step; meas = (meas_flags, pos_lag_s, hdg_lag_s), read by the core in WAVE_FILTER mode only."""
        r = rec.new_records(1, self.n_thr, rec.KIND_PROBE if probe else rec.KIND_STEP)
        r["eta"], r["nu"], r["eta_d"] = eta, nu, eta_d
        r["meas_flags"], r["pos_lag_s"], r["hdg_lag_s"] = meas
        r["eta_d_dot"], r["eta_d_ddot"] = eta_d_dot, eta_d_ddot
        r["f_fb_N"] = self.f_last if f_fb is None else f_fb
        r["alpha_fb_rad"] = self.a_last if alpha_fb is None else alpha_fb
        if mask is not None:
            r["avail_mask"] = mask
        rec.fill_cffi_in(r[0], self._in, self.n_thr)
        st = int(self.lib.dp_ctrl_step(self._ctrl, self._in, self._out))
        r["status"] = st
        r["flags"] = self._out.flags
        r["alloc_iter"] = self._out.alloc_iter
        r["f_cmd_N"] = list(self._out.f_cmd_N)[:self.n_thr]
        r["alpha_cmd_rad"] = list(self._out.alpha_cmd_rad)[:self.n_thr]
        for name in ("tau_c", "d_hat", "chi", "s_v"):
            r[name] = list(getattr(self._out, name))
        self.f_last = np.array(r["f_cmd_N"][0], dtype=float)
        self.a_last = np.array(r["alpha_cmd_rad"][0], dtype=float)
        self.last_iter = int(self._out.alloc_iter)
        self.rows.append(r)
        self.episode.append(self._ep)
        self.index.append(self._k)
        self._k += 1
        return st

    def case(self) -> Case:
        rows = np.concatenate(self.rows) if self.rows else rec.new_records(0, self.n_thr)
        return Case(self.name, self.description, self.n_thr, self.cfg, self.ctrl_cfg, rows, self.episode,
                    self.index)


def default_ctrl_cfg(overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    return cfgmod.load(cfgmod.DEFAULT_CONFIG, overrides)


# ---- the paper's scenarios ------------------------------------------------------------------------------------

def scenario_case(name: str, duration_s: float | None, probe_every: int, max_iter: int | None = None,
                  overrides: dict[str, Any] | None = None) -> Case:
    """Run a scenario in the SIL (float32 core) and turn its per-step inputs and outputs into a case.

    overrides: dotted scenario keys set for the run (as holdfast-sil run --set); they are named in the case's
    name, e.g. scenario:seagoing-hs25-est[config.alloc.U_bias=0.0].

    max_iter: the allocator's iteration cap for the run (None: the scenario's own). The WCET campaign gives the
    reference configuration's cap, so that the paper's scenarios, which solve to convergence (max_iter = 24),
    are measured as the shipped firmware runs them (D-ALLOC-7)."""
    from holdfast_sil import scenario, sim

    over: dict[str, Any] = dict(overrides or {})
    if duration_s:
        over["duration_s"] = duration_s
    if max_iter is not None:
        over["config.alloc.max_iter"] = int(max_iter)
    scn = scenario.load_scenario(name, over or None)
    res = sim.run(scn, variant="float")
    n = len(scn.specs)
    ins = res.info["inputs"]
    rows = rec.new_records(len(ins), n)
    for k in ("eta", "nu", "eta_d", "eta_d_dot", "eta_d_ddot"):
        rows[k] = ins[k]
    rows["f_fb_N"] = ins["f_fb_N"][:, :n]
    rows["alpha_fb_rad"] = ins["alpha_fb_rad"][:, :n]
    rows["avail_mask"] = ins["avail_mask"]
    for k in rec.IN_MEAS:
        rows[k] = ins[k]
    rows["status"] = res.status
    for k in ("flags", "alloc_iter"):
        rows[k] = res.out[k]
    rows["f_cmd_N"] = res.out["f_cmd_N"]
    rows["alpha_cmd_rad"] = res.out["alpha_cmd_rad"]
    for k in ("tau_c", "d_hat", "chi", "s_v"):
        rows[k] = res.out[k]
    if probe_every > 0 and scn.ctrl_cfg["alloc_enable"]:
        rows["kind"][::probe_every] = rec.KIND_PROBE
    title = getattr(scn, "title", "") or name
    tag = name + ("[" + ",".join(f"{k}={v}" for k, v in sorted((overrides or {}).items())) + "]" if overrides else "")
    return Case(f"scenario:{tag}", f"{title} ({scn.duration_s:g} s)", n, rec.cfg_bytes(scn.ctrl_cfg),
                scn.ctrl_cfg, rows, [tag] * len(rows), list(range(len(rows))))


# ---- adversarial cases ----------------------------------------------------------------------------------------

def _limits(cfg: dict[str, Any]) -> tuple[float, float, float, float]:
    lim = cfg["limits"]
    return (float(lim["pos_err_max_m"]), float(lim["speed_max_m_s"]), float(lim["yaw_rate_max_rad_s"]),
            float(cfg["alloc"]["thr"][0]["f_max_N"]))


def case_large_errors(cfg: dict[str, Any]) -> Case:
    b = CaseBuilder("adv:large-errors", "largest accepted errors in 8 directions, both yaw signs, speeds at the "
                    "limits against the error: every thruster saturated, the law's clamp active", cfg)
    pmax, vmax, rmax, _ = _limits(cfg)
    for j in range(8):
        th = j * math.pi / 4
        for ys in (1.0, -1.0):
            b.begin(f"dir{j * 45}deg-yaw{'+' if ys > 0 else '-'}")
            e = 0.99 * pmax
            for k in range(30):
                eta = (e * math.cos(th), e * math.sin(th), ys * 3.1)
                nu = (0.9 * vmax * math.cos(th), 0.9 * vmax * math.sin(th), ys * 0.9 * rmax)
                b.step(eta, nu, probe=(k % 3 == 0))
    return b.case()


def case_reversal(cfg: dict[str, Any]) -> Case:
    b = CaseBuilder("adv:reversal", "large demand reversing sign every p steps (p = 1, 2, 5): the allocator's "
                    "active set changes completely while every thruster is saturated and turning", cfg)
    pmax, _, _, _ = _limits(cfg)
    for p in (1, 2, 5):
        for axis in range(3):
            b.begin(f"period{p}-axis{axis}")
            for k in range(30):
                s = 1.0 if (k // p) % 2 == 0 else -1.0
                e = [0.0, 0.0, 0.0]
                e[axis] = s * (0.5 * pmax if axis < 2 else 3.0)
                b.step(tuple(e), (0.0, 0.0, 0.0), probe=True)
    return b.case()


def case_thruster_failure(cfg: dict[str, Any]) -> Case:
    b = CaseBuilder("adv:thruster-failure", "large error, then thruster i fails (each i, then pairs), then no "
                    "thruster at all, then all restored", cfg)
    n = b.n_thr
    full = (1 << n) - 1
    masks = [full & ~(1 << i) for i in range(n)] + [full & ~(3 << i) for i in range(n - 1)]
    for m in masks:
        b.begin(f"mask{m:0{n}b}")
        for k in range(36):
            mask = full if k < 10 else (m if k < 24 else (0 if k < 28 else full))
            b.step((300.0, -200.0, 1.0), (0.0, 0.0, 0.0), mask=mask, probe=(k % 2 == 0))
    return b.case()


def case_calm_then_kick(cfg: dict[str, Any]) -> Case:
    b = CaseBuilder("adv:calm-then-kick", "small errors until every variable is free (empty working set), then "
                    "the largest error in one step: the solve starts with the full free set", cfg)
    pmax, _, _, _ = _limits(cfg)
    for j in range(8):
        th = j * math.pi / 4 + 0.3
        b.begin(f"kick{j}")
        for k in range(30):
            b.step((0.05 * math.cos(th), 0.05 * math.sin(th), 0.001), (0.0, 0.0, 0.0), probe=(k > 20))
        for _ in range(6):
            b.step((0.99 * pmax * math.cos(th), 0.99 * pmax * math.sin(th), 3.0), (0.0, 0.0, 0.0), probe=True)
    return b.case()


def case_rejected(cfg: dict[str, Any]) -> Case:
    b = CaseBuilder("adv:rejected", "every input field in turn NaN, +Inf, -Inf, or 1 % beyond its range: "
                    "rejected (status NANINF / RANGE), between valid steps", cfg)
    pmax, vmax, rmax, fmax = _limits(cfg)
    n = b.n_thr
    b.begin("rejected")
    good: dict[str, Any] = {"eta": [10.0, -5.0, 0.2], "nu": [0.1, 0.0, 0.0], "eta_d": [0.0, 0.0, 0.0],
                            "eta_d_dot": [0.0, 0.0, 0.0], "eta_d_ddot": [0.0, 0.0, 0.0]}
    for _ in range(5):
        b.step(**{k: tuple(v) for k, v in good.items()})
    for bad in (math.nan, math.inf, -math.inf):
        for name in ("eta", "nu", "eta_d", "eta_d_dot", "eta_d_ddot", "f_fb", "alpha_fb"):
            for i in range(3 if not name.endswith("fb") else n):
                kw: dict[str, Any] = {k: list(v) for k, v in good.items()}
                if name.endswith("fb"):
                    arr = list(b.f_last if name == "f_fb" else b.a_last)
                    arr[i] = bad
                    kw[name] = arr
                else:
                    kw[name][i] = bad
                b.step(**kw)
                b.step(**{k: tuple(v) for k, v in good.items()})
    over: list[tuple[str, int, float]] = [("eta", 0, 1.01 * pmax + 10.0), ("eta", 1, -1.01 * pmax - 5.0),
                                          ("nu", 0, 1.01 * vmax), ("nu", 2, -1.01 * rmax),
                                          ("eta_d_dot", 1, 1.01 * vmax)]
    for name, i, v in over:
        kw = {k: list(vv) for k, vv in good.items()}
        kw[name][i] = v
        b.step(**kw)
        b.step(**{k: tuple(vv) for k, vv in good.items()})
    f = list(b.f_last)
    f[0] = 1.51 * fmax
    b.step(**{k: tuple(v) for k, v in good.items()}, f_fb=f)
    return b.case()


def random_episode(b: CaseBuilder, rng: np.random.Generator, name: str, n_steps: int, probe: bool) -> None:
    pmax, vmax, rmax, fmax = _limits(b.ctrl_cfg)
    n = b.n_thr
    full = (1 << n) - 1
    b.begin(name)
    scale = rng.choice([0.01, 0.1, 1.0])
    for _ in range(n_steps):
        e = rng.uniform(-1, 1, 2) * 0.99 * pmax * scale
        eta = (e[0], e[1], rng.uniform(-math.pi, math.pi))
        nu = (rng.uniform(-1, 1) * vmax * 0.5, rng.uniform(-1, 1) * vmax * 0.5, rng.uniform(-1, 1) * rmax * 0.5)
        mask = full if rng.random() < 0.85 else int(rng.integers(0, full + 1))
        own_fb = rng.random() < 0.3
        f_fb = rng.uniform(0, fmax, n) if own_fb else None
        a_fb = rng.uniform(-math.pi, math.pi, n) if own_fb else None
        b.step(eta, nu, f_fb=f_fb, alpha_fb=a_fb, mask=mask, probe=probe)


def case_random(cfg: dict[str, Any], n_episodes: int, n_steps: int, seed: int) -> Case:
    b = CaseBuilder("adv:random", f"{n_episodes} random episodes of {n_steps} steps (errors at three scales, "
                    "random masks and feedback)", cfg)
    rng = np.random.default_rng(seed)
    for j in range(n_episodes):
        random_episode(b, rng, f"random{j}", n_steps, probe=True)
    return b.case()


def case_alloc_cap(cfg_over: dict[str, Any], max_iter: int) -> Case:
    cfg = default_ctrl_cfg({"alloc": {"max_iter": max_iter}, **cfg_over})
    b = CaseBuilder(f"adv:alloc-cap{max_iter}", f"allocator iteration cap lowered to {max_iter}: reversals and "
                    "kicks that need more iterations, so the cap is really hit (DP_OK flagged ALLOC_CAP, command "
                    "still feasible)", cfg)
    pmax, _, _, _ = _limits(cfg)
    for p in (1, 3):
        b.begin(f"reversal-period{p}")
        for k in range(30):
            s = 1.0 if (k // p) % 2 == 0 else -1.0
            b.step((s * 0.5 * pmax, -s * 0.3 * pmax, s * 2.0), (0.0, 0.0, 0.0), probe=True)
    return b.case()


# ---- worst-case search ----------------------------------------------------------------------------------------

def replay_prefix(b: CaseBuilder, src: Case, episode: str, upto: int,
                  mutate: Callable[[np.ndarray], None] | None, tag: str = "") -> None:
    """Append src's episode steps 0..upto to b (the last one mutated), as a new episode.

    Episode names are unique within a case (the search's builders add a tag per mutant), so an episode is the
    run of steps from one INIT record.
    """
    sel = [i for i, (e, k) in enumerate(zip(src.episode, src.index, strict=True)) if e == episode and k <= upto]
    if len(sel) != upto + 1:
        raise ValueError(f"{src.name}: episode {episode!r} is not unique or shorter than {upto + 1} steps")
    steps = src.records[(src.records["kind"] == rec.KIND_STEP) | (src.records["kind"] == rec.KIND_PROBE)]
    b.begin(f"{episode.split('@')[0]}@{upto}{tag}")
    for j, i in enumerate(sel):
        r = steps[i].copy()
        last = j == len(sel) - 1
        if last and mutate is not None:
            mutate(r)
        b.step(tuple(r["eta"]), tuple(r["nu"]), tuple(r["eta_d"]), np.array(r["f_fb_N"]),
               np.array(r["alpha_fb_rad"]), int(r["avail_mask"]), tuple(r["eta_d_dot"]), tuple(r["eta_d_ddot"]),
               probe=last, meas=(int(r["meas_flags"]), float(r["pos_lag_s"]), float(r["hdg_lag_s"])))


def mutator(rng: np.random.Generator, cfg: dict[str, Any], n_thr: int) -> Callable[[np.ndarray], None]:
    pmax, vmax, rmax, fmax = _limits(cfg)

    def mutate(r: np.ndarray) -> None:
        op = rng.integers(0, 5)
        e = np.array(r["eta"], dtype=float) - np.array(r["eta_d"], dtype=float)
        if op == 0:
            e[:2] = np.clip(e[:2] * rng.uniform(0.5, 1.5, 2), -0.99 * pmax, 0.99 * pmax)
        elif op == 1:
            e[int(rng.integers(0, 3))] *= -1.0
        elif op == 2:
            r["f_fb_N"] = np.clip(np.array(r["f_fb_N"]) + rng.normal(0, 0.2 * fmax, n_thr), 0, fmax)
            r["alpha_fb_rad"] = np.array(r["alpha_fb_rad"]) + rng.normal(0, 0.5, n_thr)
        elif op == 3:
            r["avail_mask"] = int(r["avail_mask"]) ^ (1 << int(rng.integers(0, n_thr)))
        else:
            r["nu"] = np.clip(np.array(r["nu"]) + rng.normal(0, 0.3, 3) * [vmax, vmax, rmax],
                              [-vmax, -vmax, -rmax], [vmax, vmax, rmax]) * 0.99
        e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
        r["eta"] = np.array(r["eta_d"], dtype=float) + e

    return mutate
