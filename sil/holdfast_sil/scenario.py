"""Scenario files: one TOML file per experiment (scenarios/*.toml).

A scenario names everything a run needs: duration, seed, physics rate, initial state, setpoint, sea state,
thruster model and limits, and overrides of the controller configuration (config/holdfast.toml) such as the
observer and law choice and gains. Angles in scenario files are in degrees; the controller gets radians.

    name, title, paper, duration_s, seed, physics_hz
    vessel      "paper" (default: config/holdfast.toml) | a name in config/vessels/ | a vessel file path
                (vessels.py): the base configuration, the hull and the environment's coefficient tables
    [initial]   eta = [x m, y m, psi deg], nu = [u m/s, v m/s, r deg/s], f_N = [...], alpha_deg = [...]
    [setpoint]  eta_d = [x m, y m, psi deg]
    [sea]       case = 1 | 2 (Table 2, data/sea_states.toml) or "none"; any SeaState field overrides
    [thrusters] apply = "thrusters" | "tau_c"; T_f_s, T_a_s; limits f_max_N, df_N_s, dalpha_max_deg_s
                (written to BOTH the plant and the allocator's configuration); [[thrusters.faults]]
    [config]    any key of config/holdfast.toml (nested tables), e.g. [config.law] kind = "SFTC"
    [waves]     enabled = false | true: first-order wave motion (waves.py, D-SEA-1) in what the sensors see;
                rao_scale = [surge, sway, yaw] factors, rao_file = "wave_rao.csv" (data/ or a path)
    [sensors]   ideal = true (the paper: the true LF state) | false: GNSS, gyro, velocity sensor (sensors.py)
    [controller] nav = "measured" (dp_ctrl_cfg_t.nav.mode = DP_NAV_MODE_MEASURED, the paper) | "wave_filter"
    [metrics]   from_s = start of the station-keeping window of the at-sea metrics (default: half the run)

``load_scenario(name_or_path, overrides)`` also accepts dotted overrides such as
``{"thrusters.dalpha_max_deg_s": 20.0}`` (the sweep and ``holdfast-sil run --set`` use them).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import config as cfgmod
from . import vessels
from .environment import SeaState, sea_state_from
from .sensors import SensorError, SensorsCfg, sensors_from
from .thrusters import Fault, ThrusterSpec

REPO = Path(__file__).resolve().parents[2]
SCENARIO_DIR = REPO / "scenarios"

#: the paper's experiments, in report order
PAPER_SCENARIOS = ["sec41-sftc", "sec41-nitsm", "case1-sftc-smdo", "case1-sftc-ado", "case2-ftc-ado",
                   "case2-ftc-ado-ads"]

TOP_KEYS = {"name", "title", "paper", "duration_s", "seed", "physics_hz", "initial", "setpoint", "sea",
            "thrusters", "config", "variant_of", "notes", "waves", "sensors", "controller", "metrics", "vessel"}
#: keys of the sub-tables build() reads ([sea] is checked against SeaState, [config] against the config file)
TABLE_KEYS = {
    "initial": {"eta", "nu", "f_N", "alpha_deg"},
    "setpoint": {"eta_d"},
    "thrusters": {"apply", "T_f_s", "T_a_s", "f_max_N", "f_min_N", "df_N_s", "dalpha_max_deg_s", "faults",
                  "kind"},
    "waves": {"enabled", "rao_scale", "rao_file"},
    "controller": {"nav"},
    "metrics": {"from_s"},
}
#: [controller] nav -> dp_ctrl_cfg_t.nav.mode (firmware/core/dp_ctrl.h: DP_NAV_MODE_MEASURED = 0, _WAVE_FILTER = 1)
NAV_MODES = {"measured": ("MEASURED", 0), "wave_filter": ("WAVE_FILTER", 1)}

class ScenarioError(ValueError):
    """A scenario file or override is malformed."""


def scenario_path(name: str) -> Path:
    p = Path(name)
    if p.suffix == ".toml" and p.exists():
        return p
    cand = SCENARIO_DIR / f"{name}.toml"
    if cand.exists():
        return cand
    avail = ", ".join(sorted(q.stem for q in SCENARIO_DIR.glob("*.toml")))
    raise ScenarioError(f"no scenario {name!r} (available: {avail})")


def set_dotted(d: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    cur = d
    for p in parts[:-1]:
        nxt = cur.setdefault(p, {})
        if not isinstance(nxt, dict):
            raise ScenarioError(f"override {key}: {p} is not a table")
        cur = nxt
    cur[parts[-1]] = value


def parse_value(text: str) -> Any:
    """Parse the right-hand side of --set key=value as TOML (numbers, strings, arrays, booleans)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


@dataclass
class Scenario:
    """A loaded, validated scenario."""

    name: str
    raw: dict[str, Any]
    duration_s: float
    seed: int
    physics_hz: float
    eta0: list[float]        # m, m, rad
    nu0: list[float]         # m/s, m/s, rad/s
    eta_d: list[float]       # m, m, rad
    sea: SeaState
    apply: str               # "thrusters" or "tau_c"
    specs: list[ThrusterSpec]
    f0: list[float]
    alpha0: list[float]      # rad
    faults: list[Fault]
    ctrl_cfg: dict[str, Any]  # derived controller configuration (config.load + overrides)
    sensors: SensorsCfg = field(default_factory=SensorsCfg)
    waves_enabled: bool = False
    rao_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rao_file: str = "wave_rao.csv"
    nav: str = "measured"     # [controller] nav
    metrics_from_s: float = 0.0
    vessel: vessels.VesselInfo = vessels.PAPER

    @property
    def title(self) -> str:
        return str(self.raw.get("title", self.name))

    @property
    def dt_s(self) -> float:
        return float(self.ctrl_cfg["dt_s"])

    @property
    def n_sub(self) -> int:
        return int(round(self.physics_hz * self.dt_s))


def load_scenario(name: str, overrides: dict[str, Any] | None = None,
                  base_config: Path = cfgmod.DEFAULT_CONFIG) -> Scenario:
    """Load scenarios/NAME.toml (or a path), apply dotted overrides, validate and derive."""
    path = scenario_path(name)
    try:
        with open(path, "rb") as fh:
            raw = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from exc
    for k, v in (overrides or {}).items():
        set_dotted(raw, k, v)
    return build(raw, base_config)


def _num(x: Any, what: str) -> float:
    """A finite number (TOML integer or float; not a boolean or a string)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise ScenarioError(f"{what}: expected a finite number, got {x!r}")
    return float(x)


def _vec(x: Any, n: int, what: str) -> list[float]:
    if not isinstance(x, list) or len(x) != n:
        raise ScenarioError(f"{what}: expected a list of {n} finite numbers, got {x!r}")
    return [_num(v, what) for v in x]


def _table(raw: dict[str, Any], key: str) -> dict[str, Any]:
    """The sub-table raw[key] ({} if absent), with its keys checked against TABLE_KEYS."""
    t = raw.get(key, {})
    if not isinstance(t, dict):
        raise ScenarioError(f"[{key}]: expected a table, got {t!r}")
    unknown = set(t) - TABLE_KEYS.get(key, set(t))
    if unknown:
        raise ScenarioError(f"[{key}]: unknown keys {sorted(unknown)} (known: {', '.join(sorted(TABLE_KEYS[key]))})")
    return t


def _match_nav_to_sea(ctrl_cfg: dict[str, Any], given: Any, T01_s: float) -> None:
    """The estimator's wave peak frequency from the sea state, as a DP operator enters it (docs/nav.md, D-NAV-10):
    omega0 = omega_p = 4.85 / T1 (the ITTC spectrum's peak, = 2 pi / Tp) in every DOF, and the low-pass cut-off
    kept at the configured ratio omega_c / omega0 (default 1.1). A value given in the scenario's [config.nav]
    (or by --set config.nav.omega0_rad_s=...) wins."""
    from .waves import OMEGA_P_T1
    given = given if isinstance(given, dict) else {}
    nav_tab = ctrl_cfg["nav"]
    if "omega0_rad_s" in given:
        return
    w_p = OMEGA_P_T1 / T01_s
    w0_old = [float(x) for x in nav_tab["omega0_rad_s"]]
    nav_tab["omega0_rad_s"] = [w_p, w_p, w_p]
    if "omega_c_rad_s" not in given:
        nav_tab["omega_c_rad_s"] = [float(c) / w * w_p for c, w in zip(nav_tab["omega_c_rad_s"], w0_old, strict=True)]


def _set_nav_mode(ctrl_cfg: dict[str, Any], nav: str) -> bool:
    """Write dp_ctrl_cfg_t.nav.mode for [controller] nav into the derived configuration, in the form the
    configuration schema (config.py) declares for ``nav.mode``: an enum name or an integer. Returns False, writing
    nothing, when the schema has no nav.mode (a core without the navigation estimator): such a scenario loads, and
    ``sim.run`` refuses to run it with a clear error rather than silently running it measured."""
    name, value = NAV_MODES[nav]
    if "nav.mode" in cfgmod.ENUMS:
        mode: Any = name
    elif "nav.mode" in cfgmod.INTS:
        mode = value
    else:
        return False
    nav_tab = ctrl_cfg.setdefault("nav", {})
    if not isinstance(nav_tab, dict):
        raise ScenarioError("config.nav: expected a table")
    nav_tab["mode"] = mode
    return True


def build(raw: dict[str, Any], base_config: Path = cfgmod.DEFAULT_CONFIG) -> Scenario:
    """Validate a scenario's raw tables and derive the Scenario; every malformed value is a ScenarioError.

    A scenario's ``vessel`` key, when given, names the base configuration (its vessel file) in place of
    ``base_config``."""
    unknown = set(raw) - TOP_KEYS
    if unknown:
        raise ScenarioError(f"unknown top-level keys {sorted(unknown)}")
    vessel = vessels.PAPER
    if "vessel" in raw or base_config != cfgmod.DEFAULT_CONFIG:
        vname = raw.get("vessel", str(base_config))
        if not isinstance(vname, str):
            raise ScenarioError(f"vessel = {vname!r}: expected a vessel name or a vessel file path")
        try:
            vessel = vessels.load_info(vname)
        except vessels.VesselError as exc:
            raise ScenarioError(str(exc)) from exc
        base_config = vessel.config_path
    name = str(raw.get("name", "unnamed"))
    duration = _num(raw.get("duration_s", 500.0), "duration_s")
    if not 0 < duration <= 1.0e5:
        raise ScenarioError("duration_s must be in (0, 1e5]")
    seed = raw.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"seed: expected a whole number >= 0, got {seed!r}")
    physics_hz = _num(raw.get("physics_hz", 50.0), "physics_hz")
    ini = _table(raw, "initial")
    eta0 = _vec(ini.get("eta", [0, 0, 0]), 3, "initial.eta")
    nu0 = _vec(ini.get("nu", [0, 0, 0]), 3, "initial.nu")
    eta0[2] = math.radians(eta0[2])
    nu0[2] = math.radians(nu0[2])
    eta_d = _vec(_table(raw, "setpoint").get("eta_d", [0, 0, 0]), 3, "setpoint.eta_d")
    eta_d[2] = math.radians(eta_d[2])
    sea_spec = raw.get("sea", {"case": "none"})
    if not isinstance(sea_spec, dict):
        raise ScenarioError(f"[sea]: expected a table, got {sea_spec!r}")
    try:
        sea = sea_state_from(sea_spec)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(str(exc)) from exc

    thr = _table(raw, "thrusters")
    apply = str(thr.get("apply", "thrusters"))
    if apply not in ("thrusters", "tau_c"):
        raise ScenarioError("thrusters.apply must be 'thrusters' or 'tau_c'")

    over = raw.get("config", {})
    if not isinstance(over, dict):
        raise ScenarioError(f"[config]: expected a table, got {over!r}")
    try:
        ctrl_cfg = cfgmod.load(base_config, over)
    except cfgmod.ConfigError as exc:
        raise ScenarioError(str(exc)) from exc
    # thruster limits: one value for the plant and the allocator
    for t in ctrl_cfg["alloc"]["thr"]:
        if "kind" in thr:  # every thruster of this kind (D-ALLOC-10), e.g. "AZIMUTH_REV" with f_min_N < 0
            t["kind"] = str(thr["kind"])
        if "f_max_N" in thr:
            t["f_max_N"] = _num(thr["f_max_N"], "thrusters.f_max_N")
        if "f_min_N" in thr:
            t["f_min_N"] = _num(thr["f_min_N"], "thrusters.f_min_N")
        if "df_N_s" in thr:
            t["df_up_N_s"] = t["df_dn_N_s"] = _num(thr["df_N_s"], "thrusters.df_N_s")
        if "dalpha_max_deg_s" in thr:
            t["dalpha_max_rad_s"] = math.radians(_num(thr["dalpha_max_deg_s"], "thrusters.dalpha_max_deg_s"))
    kinds = cfgmod.ENUMS["alloc.thr.kind"][1]
    if any(t["kind"] not in kinds for t in ctrl_cfg["alloc"]["thr"]):
        raise ScenarioError(f"thrusters.kind: expected one of {', '.join(kinds)}")
    try:
        cfgmod.flatten(ctrl_cfg)  # every value a finite number or a known enum name
    except cfgmod.ConfigError as exc:
        raise ScenarioError(f"config: {exc}") from exc
    if not _num(ctrl_cfg["dt_s"], "config.dt_s") > 0.0:
        raise ScenarioError("config.dt_s must be > 0")
    n = len(ctrl_cfg["alloc"]["thr"])
    T_f_s = _num(thr.get("T_f_s", 1.0), "thrusters.T_f_s")
    T_a_s = _num(thr.get("T_a_s", 0.5), "thrusters.T_a_s")
    if T_f_s <= 0 or T_a_s <= 0:
        raise ScenarioError("thrusters.T_f_s and T_a_s must be > 0")
    specs = [ThrusterSpec(x_m=t["x_m"], y_m=t["y_m"], f_max_N=t["f_max_N"], f_min_N=t["f_min_N"],
                          df_up_N_s=t["df_up_N_s"], df_dn_N_s=t["df_dn_N_s"],
                          dalpha_max_rad_s=t["dalpha_max_rad_s"], T_f_s=T_f_s, T_a_s=T_a_s,
                          kind=t["kind"], alpha_fixed_rad=t["alpha_fixed_rad"])
             for t in ctrl_cfg["alloc"]["thr"]]
    f0 = _vec(ini.get("f_N", [0.0] * n), n, "initial.f_N")
    alpha0 = [math.radians(a) for a in _vec(ini.get("alpha_deg", [0.0] * n), n, "initial.alpha_deg")]
    faults_raw = thr.get("faults", [])
    if not isinstance(faults_raw, list) or not all(isinstance(fl, dict) for fl in faults_raw):
        raise ScenarioError(f"thrusters.faults: expected a list of tables, got {faults_raw!r}")
    try:
        faults = [Fault(**fl) for fl in faults_raw]
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"thrusters.faults: {exc}") from exc
    try:
        sens = sensors_from(raw.get("sensors"))
    except SensorError as exc:
        raise ScenarioError(str(exc)) from exc
    wv = _table(raw, "waves")
    waves_on = wv.get("enabled", False)
    if not isinstance(waves_on, bool):
        raise ScenarioError(f"waves.enabled = {waves_on!r}: expected true or false")
    scale = _vec(wv.get("rao_scale", [1.0, 1.0, 1.0]), 3, "waves.rao_scale")
    if min(scale) < 0.0:
        raise ScenarioError("waves.rao_scale: factors must be >= 0")
    rao_file = wv.get("rao_file", "wave_rao.csv")
    if not isinstance(rao_file, str):
        raise ScenarioError(f"waves.rao_file = {rao_file!r}: expected a file name")
    if waves_on and not sea.Hs_m > 0.0:
        raise ScenarioError("waves.enabled needs a sea with Hs_m > 0 ([sea])")
    ctl = _table(raw, "controller")
    nav = ctl.get("nav", "measured")
    if nav not in NAV_MODES:
        raise ScenarioError(f"controller.nav = {nav!r}: expected one of {', '.join(NAV_MODES)}")
    cfg_mode = ctrl_cfg.get("nav", {}).get("mode") if isinstance(ctrl_cfg.get("nav"), dict) else None
    if cfg_mode in NAV_MODES["wave_filter"] and not isinstance(cfg_mode, bool):  # set through [config.nav]
        if "nav" in ctl and nav != "wave_filter":
            raise ScenarioError(f"controller.nav = {nav!r} contradicts config.nav.mode = {cfg_mode!r}")
        nav = "wave_filter"
    if nav != "measured":
        _set_nav_mode(ctrl_cfg, nav)
        if nav == "wave_filter" and sea.Hs_m > 0.0:
            _match_nav_to_sea(ctrl_cfg, over.get("nav"), sea.T01_s)
        try:
            cfgmod.flatten(ctrl_cfg)
        except cfgmod.ConfigError as exc:
            raise ScenarioError(f"config: {exc}") from exc
    mfrom = _num(_table(raw, "metrics").get("from_s", duration / 2.0), "metrics.from_s")
    if mfrom < 0.0:
        raise ScenarioError(f"metrics.from_s = {mfrom:g}: must be >= 0")
    if mfrom >= duration:  # a shortened run (--set duration_s=...): its second half (metrics report from_s used)
        mfrom = duration / 2.0
    scn = Scenario(name=name, raw=raw, duration_s=duration, seed=seed, physics_hz=physics_hz, eta0=eta0,
                   nu0=nu0, eta_d=eta_d, sea=sea, apply=apply, specs=specs, f0=f0, alpha0=alpha0,
                   faults=faults, ctrl_cfg=ctrl_cfg, sensors=sens, waves_enabled=waves_on,
                   rao_scale=(scale[0], scale[1], scale[2]), rao_file=rao_file, nav=str(nav),
                   metrics_from_s=mfrom, vessel=vessel)
    n_sub = physics_hz * scn.dt_s
    if abs(n_sub - round(n_sub)) > 1e-9 or round(n_sub) < 1:
        raise ScenarioError(f"physics_hz ({physics_hz}) must be a whole multiple of the control rate "
                            f"({1.0 / scn.dt_s} Hz)")
    if apply == "tau_c" and int(ctrl_cfg["alloc_enable"]) != 0:
        raise ScenarioError("thrusters.apply = 'tau_c' needs config.alloc_enable = 0 (section 4.1)")
    return scn
