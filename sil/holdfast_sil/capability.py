"""``holdfast-sil capability``: DP capability rose, time domain (DNV-ST-0111 Level 3 style) and quasi-static.

For each environment direction theta (the direction wind, waves and current come FROM, earth frame, deg; the
vessel holds heading 0 at the origin, so theta is also the angle off the bow) and each thruster configuration
(intact, and each single thruster failure), find the strongest row of the environment table
(data/capability_env.toml, index = Beaufort number) in which the vessel holds station:

    holds(i)  <=>  max_{t >= t_w} sqrt(e_x^2 + e_y^2) <= r_max   and   max_{t >= t_w} |e_psi| <= psi_max

over a SIL run of the firmware core in the loop (the scenario's controller, observer, ADS, allocator and thruster
model, with gusts and slowly varying wave drift), t_w a warm-up. The search is a bisection on the table index,
assuming holds() is monotone in the index (the loads grow with it); row 0 (calm) holds by definition. The worst
failure per direction is the DP2 curve. A failed thruster is the SIL's ``fail_zero`` fault from t = 0, reported
(avail_mask bit cleared): the post-failure steady state, not the failure transient.

Quasi-static (Level 1/2 style) beside it: the mean load of the same coefficient tables (coeffs.py: wind and current
coefficients, 2 int S(omega) T(omega, theta) d omega for the wave drift) balanced by the firmware's allocator alone
(dp_alloc_solve of the cffi core, thruster limits of the scenario, ideal thrusters iterated to steady state):
feasible when the allocator's residual |tau - B f| stays within 1 % of tau_ref on every axis (its own
``saturated`` flag). The index is interpolated linearly between table rows and bisected to 0.01.

Every run's figures go to a table (CSV and Parquet), results are cached per cell (one JSON file per cell,
keyed by the settings that affect it), so an interrupted analysis resumes where it stopped.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import json
import math
import os
import time
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import coeffs, runner
from .environment import KNOT, SeaState, ittc_spectrum

ENV_TABLE = coeffs.DATA / "capability_env.toml"
#: T1 = Tp * (4/5 * 691)^(1/4) / (2 pi): the ITTC spectrum's mean period from its peak period
T1_PER_TP = (0.8 * 691.0) ** 0.25 / (2.0 * math.pi)
INTACT = -1


class CapabilityError(ValueError):
    """Malformed capability settings or environment table."""


@dataclass(frozen=True)
class EnvRow:
    """One row of the environment table."""

    index: float
    wind_mps: float
    Hs_m: float
    Tp_s: float
    current_mps: float


def load_env_table(path: Path = ENV_TABLE) -> list[EnvRow]:
    """Read and check an environment table (TOML: columns + rows; see data/capability_env.toml)."""
    try:
        with open(path, "rb") as fh:
            raw = tomllib.load(fh)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise CapabilityError(f"{path}: {exc}") from exc
    cols = raw.get("columns")
    want = ["beaufort", "wind_mps", "Hs_m", "Tp_s", "current_mps"]
    if cols != want:
        raise CapabilityError(f"{path}: columns must be {want}")
    rows = []
    for r in raw.get("rows", []):
        if (not isinstance(r, list) or len(r) != 5
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in r)):
            raise CapabilityError(f"{path}: row {r!r}: expected 5 finite numbers")
        if min(r[1:]) < 0.0:
            raise CapabilityError(f"{path}: row {r!r}: values must be >= 0")
        rows.append(EnvRow(*(float(x) for x in r)))
    if len(rows) < 2:
        raise CapabilityError(f"{path}: at least two rows needed")
    for a, b in zip(rows, rows[1:], strict=False):
        if not (b.index > a.index and b.wind_mps >= a.wind_mps and b.Hs_m >= a.Hs_m
                and b.current_mps >= a.current_mps):
            raise CapabilityError(f"{path}: rows must grow in index, wind, Hs and current ({a} -> {b})")
        if b.Hs_m > 0.0 and b.Tp_s <= 0.0:
            raise CapabilityError(f"{path}: Tp_s must be > 0 where Hs_m > 0 ({b})")
    if rows[0].wind_mps or rows[0].Hs_m or rows[0].current_mps:
        raise CapabilityError(f"{path}: the first row must be calm (it holds by definition)")
    return rows


def interp_row(rows: list[EnvRow], x: float) -> EnvRow:
    """Row at fractional position x in [0, len-1] (linear between rows)."""
    x = min(max(x, 0.0), len(rows) - 1.0)
    i = min(int(x), len(rows) - 2)
    fr = x - i
    a, b = rows[i], rows[i + 1]
    return EnvRow(*(va + fr * (vb - va) for va, vb in zip(astuple_row(a), astuple_row(b), strict=True)))


def astuple_row(r: EnvRow) -> tuple[float, float, float, float, float]:
    return (r.index, r.wind_mps, r.Hs_m, r.Tp_s, r.current_mps)


@dataclass
class Settings:
    """Everything that defines the analysis (and therefore the cache key of each cell)."""

    scenario: str = "case2-ftc-ado-ads-kchi-half"  # controller, observer, ADS, allocator, thrusters (holdfast default)
    directions_deg: list[float] = field(default_factory=lambda: [float(d) for d in range(0, 360, 10)])
    failures: list[int] | None = None    # thrusters failed one at a time (None: every thruster)
    duration_s: float = 1200.0
    warmup_s: float = 300.0
    pos_limit_m: float = 5.0             # acceptance: max radial position excursion after warm-up
    psi_limit_deg: float = 3.0           # acceptance: max heading excursion after warm-up
    seed: int = 1
    wind_offset_deg: float = 0.0         # wind, waves, current directions relative to theta (0: collinear)
    wave_offset_deg: float = 0.0
    current_offset_deg: float = 0.0
    variant: str = "double"
    env_table: str = str(ENV_TABLE)

    def check(self) -> None:
        if not self.directions_deg:
            raise CapabilityError("at least one direction needed")
        if not all(math.isfinite(d) for d in self.directions_deg):
            raise CapabilityError("directions must be finite")
        if not (0.0 <= self.warmup_s < self.duration_s):
            raise CapabilityError("need 0 <= warmup_s < duration_s")
        if not (self.pos_limit_m > 0.0 and self.psi_limit_deg > 0.0):
            raise CapabilityError("acceptance limits must be > 0")

    def run_key(self) -> dict[str, Any]:
        """The fields a single run depends on (not the direction list or the failure list)."""
        d = asdict(self)
        d.pop("directions_deg")
        d.pop("failures")
        d["env_rows"] = [astuple_row(r) for r in load_env_table(Path(self.env_table))]
        d.pop("env_table")
        return d


def config_name(failed: int) -> str:
    return "intact" if failed == INTACT else f"T{failed + 1} failed"


def cell_overrides(st: Settings, row: EnvRow, theta_deg: float, failed: int) -> dict[str, Any]:
    """Scenario overrides of one run: vessel at the origin on heading 0 = setpoint, the row's environment."""
    sea: dict[str, Any] = {
        "Hs_m": row.Hs_m, "T01_s": max(row.Tp_s * T1_PER_TP, 1.0), "wind_kn": row.wind_mps / KNOT,
        "current_kn": row.current_mps / KNOT,
        "wind_from_deg": (theta_deg + st.wind_offset_deg) % 360.0,
        "wave_from_deg": (theta_deg + st.wave_offset_deg) % 360.0,
        "current_from_deg": (theta_deg + st.current_offset_deg) % 360.0}
    over: dict[str, Any] = {"duration_s": st.duration_s, "seed": st.seed, "sea": sea,
                            "initial.eta": [0.0, 0.0, 0.0], "initial.nu": [0.0, 0.0, 0.0],
                            "setpoint.eta_d": [0.0, 0.0, 0.0], "thrusters.faults": []}
    if failed != INTACT:
        over["thrusters.faults"] = [{"thruster": failed, "kind": "fail_zero", "t_s": 0.0, "report": True,
                                     "detect_s": 0.0}]
    return over


def run_cell(st_dict: dict[str, Any], theta_deg: float, failed: int, index_pos: int) -> dict[str, Any]:
    """One time-domain run (executes on a worker): figures of the cell, JSON-serialisable."""
    from . import environment, sim
    from .scenario import load_scenario
    # every direction and failure of a row runs the same sea: its series are computed once per worker
    environment.keep_precomputed(len(load_env_table(Path(st_dict["env_table"]))))
    st = Settings(**st_dict)
    rows = load_env_table(Path(st.env_table))
    row = rows[index_pos]
    scn = load_scenario(st.scenario, cell_overrides(st, row, theta_deg, failed))
    t0 = time.perf_counter()
    res = sim.run(scn, variant=st.variant)
    wall = time.perf_counter() - t0
    e = res.error()
    win = res.t >= st.warmup_s - 1e-9
    rad = np.hypot(e[win, 0], e[win, 1])
    psi = np.degrees(np.abs(e[win, 2]))
    fmax = np.array([s.f_max_N for s in scn.specs])
    util = res.f_act[win] / fmax
    avail = [i for i in range(len(scn.specs)) if i != failed]
    finite = bool(np.all(np.isfinite(res.eta)))
    max_pos = float(rad.max()) if finite else math.inf
    max_psi = float(psi.max()) if finite else math.inf
    return {"direction_deg": float(theta_deg), "config": config_name(failed), "failed_thruster": int(failed),
            "index_pos": int(index_pos), "index": row.index, "wind_mps": row.wind_mps, "Hs_m": row.Hs_m,
            "Tp_s": row.Tp_s, "current_mps": row.current_mps,
            "max_pos_m": max_pos, "max_psi_deg": max_psi,
            "mean_pos_m": float(rad.mean()) if finite else math.inf,
            "max_abs_ex_m": float(np.abs(e[win, 0]).max()), "max_abs_ey_m": float(np.abs(e[win, 1]).max()),
            "mean_util": float(util[:, avail].mean()), "max_util": float(util[:, avail].max()),
            "mean_load_kN": [float(x) / 1e3 for x in res.d[win].mean(axis=0)],
            "holds": bool(finite and max_pos <= st.pos_limit_m and max_psi <= st.psi_limit_deg),
            "steps_not_ok": int(np.count_nonzero(res.status != 0)), "finite": finite,
            "sim_s": float(st.duration_s), "wall_s": wall, "pid": os.getpid()}


# ---------------------------------------------------------------------------------------------------------------
# the bisection driver

@dataclass
class Chain:
    """Bisection state of one (direction, configuration): lo holds, hi fails (hi = n_rows: beyond the table)."""

    theta_deg: float
    failed: int
    lo: int
    hi: int

    @property
    def done(self) -> bool:
        return self.hi - self.lo <= 1

    def mid(self) -> int:
        return (self.lo + self.hi) // 2


class Cache:
    """One JSON file per cell under DIR/<settings hash>/ (written atomically): an interrupted analysis resumes."""

    def __init__(self, directory: Path | None, st: Settings) -> None:
        self.dir = None
        if directory is not None:
            key = json.dumps(st.run_key(), sort_keys=True)
            self.dir = Path(directory) / hashlib.sha256(key.encode()).hexdigest()[:16]
            self.dir.mkdir(parents=True, exist_ok=True)
            (self.dir / "settings.json").write_text(key + "\n")

    def _path(self, theta: float, failed: int, pos: int) -> Path:
        assert self.dir is not None
        return self.dir / f"d{theta:08.3f}_f{failed:+d}_i{pos:02d}.json"

    def get(self, theta: float, failed: int, pos: int) -> dict[str, Any] | None:
        if self.dir is None:
            return None
        p = self._path(theta, failed, pos)
        if not p.exists():
            return None
        return dict(json.loads(p.read_text()))

    def put(self, rec: dict[str, Any]) -> None:
        if self.dir is None:
            return
        p = self._path(rec["direction_deg"], rec["failed_thruster"], rec["index_pos"])
        tmp = p.with_suffix(".tmp")
        tmp.write_text(json.dumps(rec) + "\n")
        tmp.replace(p)


def n_thrusters(st: Settings) -> int:
    from .scenario import load_scenario
    return len(load_scenario(st.scenario).specs)


def time_domain(st: Settings, ex: runner.Executor, cache_dir: Path | None = None,
                progress: bool = False) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Bisect every (direction, configuration) chain; returns (every run's record, statistics)."""
    st.check()
    rows = load_env_table(Path(st.env_table))
    n_rows = len(rows)
    n_thr = n_thrusters(st)
    fails = list(range(n_thr)) if st.failures is None else list(st.failures)
    if any(not 0 <= f < n_thr for f in fails) or len(set(fails)) != len(fails):
        raise CapabilityError(f"failures {[f + 1 for f in fails]}: expected distinct thruster numbers 1..{n_thr}")
    cache = Cache(cache_dir, st)
    chains = [Chain(float(th), f, 0, n_rows) for th in st.directions_deg for f in [INTACT, *fails]]
    st_dict = asdict(st)
    records: list[dict[str, Any]] = []
    pending: dict[Any, Chain] = {}
    n_cached = 0
    bar = None
    if progress:
        from tqdm import tqdm  # type: ignore[import-untyped,unused-ignore]
        bar = tqdm(total=len(chains), desc="capability cells", unit="cell")
    t0 = time.perf_counter()

    def advance(ch: Chain, rec: dict[str, Any]) -> None:
        records.append(rec)
        if rec["holds"]:
            ch.lo = rec["index_pos"]
        else:
            ch.hi = rec["index_pos"]
        if ch.done and bar is not None:
            bar.update(1)

    def feed(ch: Chain) -> None:
        nonlocal n_cached
        while not ch.done:
            m = ch.mid()
            hit = cache.get(ch.theta_deg, ch.failed, m)
            if hit is None:
                pending[ex.submit(run_cell, st_dict, ch.theta_deg, ch.failed, m)] = ch
                return
            n_cached += 1
            hit["cached"] = True
            advance(ch, hit)

    for ch in chains:
        feed(ch)
    while pending:
        for h, rec in ex.wait_any(list(pending)):
            ch = pending.pop(h)
            rec["cached"] = False
            cache.put(rec)
            advance(ch, rec)
            feed(ch)
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - t0
    records.sort(key=lambda r: (r["direction_deg"], r["failed_thruster"], r["index_pos"]))
    run_s = sum(r["wall_s"] for r in records if not r["cached"])
    stats = {"wall_s": wall, "runs": len(records), "runs_cached": n_cached,
             "run_core_hours": run_s / 3600.0, "workers": ex.n_workers,
             "worker_core_hours": wall * ex.n_workers / 3600.0,
             "sim_s_per_wall_s_per_core": (sum(r["sim_s"] for r in records if not r["cached"]) / run_s
                                           if run_s > 0 else None)}
    return records, stats


def capability_table(st: Settings, records: list[dict[str, Any]]) -> dict[tuple[float, int], float]:
    """(direction, failed) -> the strongest table index that holds (row 0, calm, if none ran and held)."""
    rows = load_env_table(Path(st.env_table))
    out: dict[tuple[float, int], float] = {}
    best: dict[tuple[float, int], int] = {}
    for r in records:
        k = (r["direction_deg"], r["failed_thruster"])
        best.setdefault(k, 0)
        if r["holds"]:
            best[k] = max(best[k], r["index_pos"])
    for k, pos in best.items():
        out[k] = rows[pos].index
    return out


# ---------------------------------------------------------------------------------------------------------------
# quasi-static

@functools.lru_cache(maxsize=8)
def _vessel_of(scenario_name: str) -> Any:
    """The vessel (vessels.VesselInfo) a scenario runs: its geometry and coefficient tables."""
    from .scenario import load_scenario
    return load_scenario(scenario_name).vessel


def mean_load(row: EnvRow, theta_deg: float, st: Settings, n_omega: int = 2000) -> np.ndarray:
    """Mean environmental load (X N, Y N, N N m) on heading 0 for a table row, from the coefficient tables:
    0.5 C_w(g_w) rho_a V^2 L^2 + 0.5 C_c(g_c) rho_w V_c^2 L^2 + g(g_a) 2 int S(omega) T0(omega) d omega
    (L^3 for the yaw moments; the SIL environment's eq. 45 without its gusts and slowly varying part)."""
    vessel = _vessel_of(st.scenario)
    L = vessel.geom.L_m
    sea = SeaState()
    wind = coeffs.read_table("wind_coeffs.csv", vessel.data_dir)
    cur = coeffs.read_table("current_coeffs.csv", vessel.data_dir)
    gdir = coeffs.read_table("wave_drift_dir.csv", vessel.data_dir)
    drift = coeffs.read_table("wave_drift_freq.csv", vessel.data_dir)

    def at(tab: np.ndarray, g: float) -> np.ndarray:
        return np.array([np.interp(g % 360.0, tab[:, 0], tab[:, j], period=360.0) for j in (1, 2, 3)])

    gw = (theta_deg + st.wind_offset_deg) % 360.0
    gc = (theta_deg + st.current_offset_deg) % 360.0
    ga = (theta_deg + st.wave_offset_deg) % 360.0
    qw = 0.5 * coeffs.RHO_AIR * row.wind_mps ** 2 * L ** 2
    qc = 0.5 * coeffs.RHO_WATER * row.current_mps ** 2 * L ** 2
    tw = qw * at(wind, gw)
    tc = qc * at(cur, gc)
    tw[2] *= L
    tc[2] *= L
    ta = np.zeros(3)
    if row.Hs_m > 0.0:
        w = np.linspace(sea.omega_min, sea.omega_max, n_omega)
        S = ittc_spectrum(w, row.Hs_m, max(row.Tp_s * T1_PER_TP, 1.0))
        T0 = np.column_stack([np.interp(w, drift[:, 0], drift[:, c]) for c in (1, 2, 3)])
        m = 2.0 * np.trapezoid(S[:, None] * T0, w, axis=0)
        ta = at(gdir, ga) * m
    return np.asarray(tw + tc + ta)


class StaticAllocator:
    """The firmware's allocator (dp_alloc_solve, cffi core) with the scenario's thruster limits, ideal thrusters."""

    def __init__(self, st: Settings) -> None:
        from . import config as cfgmod
        from .link import load_core
        from .scenario import load_scenario
        self.core = load_core(st.variant)
        ffi, lib = self.core.ffi, self.core.lib
        scn = load_scenario(st.scenario)
        self.cfg = ffi.new("dp_ctrl_cfg_t *")
        lib.dp_ctrl_default_cfg(self.cfg)
        cfgmod.fill_cffi(self.cfg, scn.ctrl_cfg)
        self.n = int(self.cfg.alloc.n_thr)
        self.a = ffi.new("dp_alloc_t *")
        self.f = ffi.new("dp_real_t[]", 16)
        self.al = ffi.new("dp_real_t[]", 16)
        self.info = ffi.new("dp_alloc_info_t *")
        self.tau = ffi.new("dp_real_t[3]")

    def feasible(self, tau: np.ndarray, failed: int, steps: int = 600) -> tuple[bool, float]:
        """Hold tau from rest for `steps` periods (rates and slews limited as on the real thrusters); feasible if
        the last solve is not saturated. Returns (feasible, max thrust utilisation)."""
        lib = self.core.lib
        st = lib.dp_alloc_init(self.a, self.core.ffi.addressof(self.cfg.alloc), self.core.ffi.NULL,
                               self.core.ffi.NULL)
        if st != 0:
            raise CapabilityError(f"dp_alloc_init refused the scenario's allocator configuration ({st})")
        mask = (1 << self.n) - 1
        if failed != INTACT:
            mask &= ~(1 << failed)
        for i in range(3):
            self.tau[i] = float(tau[i])
        for _ in range(steps):
            lib.dp_alloc_solve(self.a, self.tau, mask, self.f, self.al, self.info)
        util = max(self.f[i] / self.cfg.alloc.thr[i].f_max_N for i in range(self.n))
        return (not bool(self.info.saturated)), float(util)


def quasi_static(st: Settings, tol: float = 0.01) -> list[dict[str, Any]]:
    """Per direction and configuration: the largest (fractional) table position whose mean load the allocator
    balances, by bisection to tol (table rows interpolated linearly)."""
    rows = load_env_table(Path(st.env_table))
    alloc = StaticAllocator(st)
    fails = list(range(alloc.n)) if st.failures is None else list(st.failures)
    out = []
    for th in st.directions_deg:
        for f in [INTACT, *fails]:
            def ok(x: float, th: float = float(th), f: int = f) -> bool:
                return alloc.feasible(-mean_load(interp_row(rows, x), th, st), f)[0]
            lo, hi = 0.0, float(len(rows) - 1)
            if ok(hi):
                lo = hi
            else:
                while hi - lo > tol:
                    m = 0.5 * (lo + hi)
                    if ok(m):
                        lo = m
                    else:
                        hi = m
            r = interp_row(rows, lo)
            out.append({"direction_deg": float(th), "config": config_name(f), "failed_thruster": f,
                        "qs_index": r.index, "qs_wind_mps": r.wind_mps})
    return out


# ---------------------------------------------------------------------------------------------------------------
# outputs

def summary(st: Settings, records: list[dict[str, Any]], qs: list[dict[str, Any]] | None) -> dict[str, Any]:
    cap = capability_table(st, records)
    dirs = [float(d) for d in st.directions_deg]
    fails = sorted({k[1] for k in cap} - {INTACT})
    intact = [cap[(d, INTACT)] for d in dirs]
    per_fail = {f: [cap[(d, f)] for d in dirs] for f in fails}
    dp2 = [min(per_fail[f][i] for f in fails) if fails else intact[i] for i in range(len(dirs))]
    def worst(i: int) -> int:
        return min(fails, key=lambda f: (per_fail[f][i], f)) if fails else INTACT

    worst_f = [worst(i) for i in range(len(dirs))]
    out: dict[str, Any] = {
        "directions_deg": dirs, "intact": intact, "dp2": dp2, "dp2_worst_failure": [config_name(f) for f in worst_f],
        "failures": {config_name(f): per_fail[f] for f in fails},
        # holdfast's capability numbers (docs/capability.md): the Beaufort number held from EVERY direction
        "capability_number_intact": min(intact), "capability_number_dp2": min(dp2),
        "mean_index_intact": float(np.mean(intact)), "mean_index_dp2": float(np.mean(dp2)),
    }
    if qs is not None:
        qmap = {(q["direction_deg"], q["failed_thruster"]): q["qs_index"] for q in qs}
        out["qs_intact"] = [qmap[(d, INTACT)] for d in dirs]
        out["qs_dp2"] = [min(qmap[(d, f)] for f in fails) if fails else qmap[(d, INTACT)] for d in dirs]
        out["qs_capability_number_intact"] = float(math.floor(min(out["qs_intact"]) + 1e-9))
        out["qs_capability_number_dp2"] = float(math.floor(min(out["qs_dp2"]) + 1e-9))
    return out


COLUMNS = ["direction_deg", "config", "failed_thruster", "index_pos", "index", "wind_mps", "Hs_m", "Tp_s",
           "current_mps", "holds", "max_pos_m", "max_psi_deg", "mean_pos_m", "max_abs_ex_m", "max_abs_ey_m",
           "mean_util", "max_util", "mean_load_X_kN", "mean_load_Y_kN", "mean_load_N_kNm", "steps_not_ok",
           "finite", "sim_s", "wall_s", "cached"]


def flat(rec: dict[str, Any]) -> dict[str, Any]:
    r = dict(rec)
    lx, ly, ln = r.pop("mean_load_kN")
    r.update(mean_load_X_kN=lx, mean_load_Y_kN=ly, mean_load_N_kNm=ln)
    return {k: r[k] for k in COLUMNS}


def write_tables(outdir: Path, records: list[dict[str, Any]]) -> tuple[Path, Path]:
    import pyarrow as pa
    import pyarrow.parquet as pq
    rows = [flat(r) for r in records]
    p_csv = outdir / "capability_runs.csv"
    with open(p_csv, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    p_pq = outdir / "capability_runs.parquet"
    pq.write_table(pa.Table.from_pylist(rows), p_pq)
    return p_csv, p_pq


def rose_figure(path: Path, st: Settings, summ: dict[str, Any]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    th = np.radians(summ["directions_deg"] + summ["directions_deg"][:1])

    def closed(v: list[float]) -> list[float]:
        return list(v) + list(v[:1])

    rows = load_env_table(Path(st.env_table))
    fig = plt.figure(figsize=(7.5, 7.5))
    ax: Any = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    for i, (name, v) in enumerate(summ["failures"].items()):
        ax.plot(th, closed(v), lw=1.0, ls=":", color=f"C{(4 + i) % 10}", label=name)
    ax.plot(th, closed(summ["intact"]), lw=2.2, color="C0", label="intact (time domain)")
    ax.plot(th, closed(summ["dp2"]), lw=2.2, ls="--", color="C3", label="worst single failure (DP2)")
    if "qs_intact" in summ:
        ax.plot(th, closed(summ["qs_intact"]), lw=1.2, color="C0", alpha=0.5, label="intact (quasi-static)")
        ax.plot(th, closed(summ["qs_dp2"]), lw=1.2, ls="--", color="C3", alpha=0.5, label="DP2 (quasi-static)")
    ax.set_rlim(0, rows[-1].index)
    ax.set_rticks([r.index for r in rows[1:]])
    ax.set_title("DP capability (Beaufort number held; environment from the direction shown,\n"
                 f"wind, waves, current collinear; vessel heading 0; {st.scenario})", fontsize=9)
    ax.legend(loc="lower left", bbox_to_anchor=(-0.12, -0.14), fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def markdown(st: Settings, summ: dict[str, Any], stats: dict[str, Any]) -> str:
    rows = load_env_table(Path(st.env_table))
    fails = list(summ["failures"])
    L = ["## DP capability (time domain, firmware in the loop)\n",
         f"Scenario `{st.scenario}` (controller, observer, ADS, allocator and thruster model); vessel at the "
         f"setpoint, heading 0; wind, waves and current from the direction shown (offsets "
         f"{st.wind_offset_deg:g}/{st.wave_offset_deg:g}/{st.current_offset_deg:g} deg). Runs of "
         f"{st.duration_s:g} s, seed {st.seed}; acceptance after a {st.warmup_s:g} s warm-up: radial position "
         f"excursion <= {st.pos_limit_m:g} m and heading excursion <= {st.psi_limit_deg:g} deg. Failures: "
         "`fail_zero` of one thruster from t = 0, reported to the controller. Environment table: "
         f"`{Path(st.env_table).name}` ({len(rows)} rows). Quasi-static: mean loads of the same coefficient tables "
         "against the firmware allocator alone.\n",
         f"**Capability number** (Beaufort number held from every direction): intact "
         f"**{summ['capability_number_intact']:g}**, worst single failure (DP2) **{summ['capability_number_dp2']:g}**"
         + (f"; quasi-static {summ['qs_capability_number_intact']:g} / {summ['qs_capability_number_dp2']:g}"
            if "qs_intact" in summ else "") + ".\n",
         "| from (deg) | intact | " + " | ".join(fails) + " | DP2 (worst) | worst failure |"
         + (" QS intact | QS DP2 |" if "qs_intact" in summ else ""),
         "|---:|---:|" + "---:|" * len(fails) + "---:|---|" + ("---:|---:|" if "qs_intact" in summ else "")]
    for i, d in enumerate(summ["directions_deg"]):
        line = (f"| {d:g} | {summ['intact'][i]:g} | " + " | ".join(f"{summ['failures'][f][i]:g}" for f in fails)
                + f" | {summ['dp2'][i]:g} | {summ['dp2_worst_failure'][i]} |")
        if "qs_intact" in summ:
            line += f" {summ['qs_intact'][i]:.2f} | {summ['qs_dp2'][i]:.2f} |"
        L.append(line)
    odd = [f"{d:g}" for i, d in enumerate(summ["directions_deg"])
           if any(v[i] > summ["intact"][i] for v in summ["failures"].values())]
    L.append("")
    if odd:
        L.append(f"A failure case holds a stronger row than the intact vessel from {', '.join(odd)} deg: one "
                 "realisation per cell near the limit (the excursion there is set by the largest gust group of "
                 "the run); `--seed` runs another.\n")
    sp = stats.get("sim_s_per_wall_s_per_core")
    L.append(f"{stats['runs']} runs ({stats['runs_cached']} from the cache) in {stats['wall_s']:.0f} s wall on "
             f"{stats['workers']} worker(s): {stats['run_core_hours']:.3f} core-hours in the runs, "
             f"{stats['worker_core_hours']:.3f} worker-hours reserved"
             + (f"; {sp:.0f} s simulated per wall-second per core" if sp else "") + ".\n")
    return "\n".join(L) + "\n"


def write_outputs(outdir: Path, st: Settings, records: list[dict[str, Any]], stats: dict[str, Any],
                  qs: list[dict[str, Any]] | None) -> dict[str, Any]:
    outdir.mkdir(parents=True, exist_ok=True)
    summ = summary(st, records, qs)
    write_tables(outdir, records)
    (outdir / "capability.json").write_text(json.dumps({"settings": asdict(st), "summary": summ, "stats": stats,
                                                        "quasi_static": qs}, indent=1) + "\n")
    rose_figure(outdir / "capability-rose.png", st, summ)
    (outdir / "capability.md").write_text(markdown(st, summ, stats))
    return summ


def run_capability(outdir: Path, st: Settings, scheduler: str | None = "local", n_workers: int = 0,
                   cache_dir: Path | None = None, with_qs: bool = True, progress: bool = True,
                   inline: bool = False) -> dict[str, Any]:
    """The whole analysis: time domain on Dask (or inline), quasi-static, outputs. Returns the summary."""
    ex: runner.Executor = runner.InlineExecutor() if inline else runner.DaskExecutor(scheduler, n_workers)
    with ex:
        records, stats = time_domain(st, ex, cache_dir, progress)
    qs = quasi_static(st) if with_qs else None
    return write_outputs(outdir, st, records, stats, qs)
