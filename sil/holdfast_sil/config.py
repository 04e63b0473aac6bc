"""One configuration, many consumers.

``config/holdfast.toml`` mirrors the C struct ``dp_ctrl_cfg_t`` (firmware/core/dp_ctrl.h) field for field. This
module is the only place that maps the file onto the struct: ``tools/gen_config.py`` uses it to generate the
firmware's ``dp_ctrl_default_cfg()``, and the SIL uses it to fill the struct through cffi. Scenario files override
any key with the same nesting.

Derived fields (never written in the file): ``alloc.n_thr = len(alloc.thr)``, ``alloc.dt_s = dt_s``,
``thr[i].n_sectors = len(sectors)``. (Eq. 34 takes its K_chi from ``ads.K_chi``: one parameter, one field.)
"""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
DEFAULT_CONFIG = REPO / "config" / "holdfast.toml"

#: string-valued enum fields -> (C enum prefix, allowed names in C enum order)
ENUMS: dict[str, tuple[str, tuple[str, ...]]] = {
    "obs.kind": ("DP_OBS_", ("NONE", "SMDO", "ADO")),
    "law.kind": ("DP_LAW_", ("FTC", "SFTC", "NITSM", "PID")),
    "law.phidot_mode": ("DP_PHIDOT_", ("PRINTED", "REGULARISED", "DIFF")),
    "law.theta_mode": ("DP_THETA_", ("PRINTED", "REGULARISED", "OFF")),
    "law.nitsm_sign": ("DP_NITSM_", ("CORRECTED", "PRINTED")),
    "nav.mode": ("DP_NAV_MODE_", ("MEASURED", "WAVE_FILTER")),
    "alloc.thr.kind": ("DP_THR_", ("AZIMUTH", "AZIMUTH_REV", "TUNNEL")),  # D-ALLOC-10
}
#: tables a configuration may leave out (the firmware default then applies): the estimator, MEASURED by default
OPTIONAL = {"nav", "conseq"}
#: the vessel file's SIL-only table (vessels.py): never part of dp_ctrl_cfg_t, removed by load()
VESSEL_KEY = "vessel"
#: integer (non-real) fields
INTS = {"alloc_enable", "ads.enable", "alloc.n_thr", "alloc.max_iter", "alloc.thr.n_sectors", "nav.reacq_n",
        "nav.explicit_gains", "nav.vel_aid", "conseq.enable", "conseq.n_iter", "conseq.iter_case"}


class ConfigError(ValueError):
    """A configuration file or override is malformed."""


def deep_merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Return base updated recursively by over (lists and scalars replace, tables merge)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load(path: Path | str = DEFAULT_CONFIG, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Load the TOML file, apply overrides, add the derived fields and check the shape."""
    with open(path, "rb") as fh:
        cfg = tomllib.load(fh)
    cfg.pop(VESSEL_KEY, None)  # the SIL's [vessel] table of a vessel file (vessels.py), not the controller's
    if overrides:
        cfg = deep_merge(cfg, overrides)
    return derive(cfg)


def derive(cfg: dict[str, Any]) -> dict[str, Any]:
    """Add derived fields and validate types (ranges are the firmware's job: dp_ctrl_init checks them)."""
    cfg = copy.deepcopy(cfg)
    try:
        thr = cfg["alloc"]["thr"]
        cfg["alloc"]["n_thr"] = len(thr)
        cfg["alloc"]["dt_s"] = cfg["dt_s"]
        for t in thr:
            t.setdefault("kind", "AZIMUTH")
            t.setdefault("alpha_fixed_rad", 0.0)
            sectors = t.get("sectors", [])
            t["n_sectors"] = len(sectors)
            t["sectors"] = [{"lo_rad": float(a), "hi_rad": float(b)} for a, b in sectors]
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"configuration is missing or mis-shapes a field: {exc}") from exc
    for key, (_, names) in ENUMS.items():
        if key == "alloc.thr.kind":
            vals = [t["kind"] for t in cfg["alloc"]["thr"]]
        else:
            sect, field = key.split(".")
            if sect in OPTIONAL and field not in cfg.get(sect, {}):
                continue  # an optional table left out keeps the firmware default (dp_ctrl_default_cfg)
            vals = [cfg[sect][field]]
        for val in vals:
            if val not in names:
                raise ConfigError(f"{key} = {val!r}: expected one of {', '.join(names)}")
    return cfg


def enum_value(key: str, name: str) -> int:
    """Integer value of a string enum field (C enum order)."""
    return ENUMS[key][1].index(name)


def flatten(cfg: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """Flatten to (C lvalue path, value) pairs, e.g. ('alloc.thr[0].x_m', 23.0), ('model.M[0][1]', 0.0).

    Values are floats, ints or ('enum', C name) tuples; lists become indexed paths.
    """
    out: list[tuple[str, Any]] = []

    def walk(obj: Any, path: str, schema_key: str) -> None:
        if isinstance(obj, dict):
            for k, v in obj.items():
                walk(v, f"{path}.{k}" if path else k, f"{schema_key}.{k}" if schema_key else k)
        elif isinstance(obj, list):
            for i, v in enumerate(obj):
                walk(v, f"{path}[{i}]", schema_key)
        elif isinstance(obj, str):
            if schema_key not in ENUMS:
                raise ConfigError(f"{path}: unexpected string {obj!r}")
            pre, _ = ENUMS[schema_key]
            out.append((path, ("enum", pre + obj, enum_value(schema_key, obj))))
        elif isinstance(obj, bool) or schema_key in INTS:
            out.append((path, int(obj)))
        elif isinstance(obj, (int, float)):
            if not math.isfinite(float(obj)):
                raise ConfigError(f"{path}: not finite")
            out.append((path, float(obj)))
        else:
            raise ConfigError(f"{path}: unsupported value {obj!r}")

    walk(cfg, prefix, "")
    return out


def _parse_path(path: str) -> list[str | int]:
    """'alloc.thr[0].x_m' -> ['alloc', 'thr', 0, 'x_m']."""
    out: list[str | int] = []
    for part in path.split("."):
        name, _, rest = part.partition("[")
        if name:
            out.append(name)
        while rest:
            idx, _, rest = rest.partition("]")
            out.append(int(idx))
            rest = rest[1:] if rest.startswith("[") else rest
    return out


def fill_cffi(cstruct: Any, cfg: dict[str, Any]) -> int:
    """Write every field of the (derived) configuration dict into a cffi ``dp_ctrl_cfg_t *``.

    The struct should first hold ``dp_ctrl_default_cfg()`` so that fields the file does not name keep their
    firmware defaults. Returns the number of fields written; raises ConfigError for a path the struct lacks.
    """
    n = 0
    for path, value in flatten(cfg):
        keys = _parse_path(path)
        obj = cstruct
        try:
            for k in keys[:-1]:
                obj = obj[k] if isinstance(k, int) else getattr(obj, k)
            last = keys[-1]
            v = value[2] if isinstance(value, tuple) else value
            if isinstance(last, int):
                obj[last] = v
            else:
                setattr(obj, last, v)
        except (AttributeError, IndexError, TypeError, OverflowError) as exc:
            raise ConfigError(f"{path}: cannot be written to dp_ctrl_cfg_t ({exc})") from exc
        n += 1
    return n
