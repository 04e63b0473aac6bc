"""Vessel files: one TOML file per ship (docs/vessels.md, "Bring your own vessel").

A vessel file is a controller configuration in the schema of ``config/holdfast.toml`` (model, gains, thrusters:
what ``tools/gen_config.py`` compiles into the firmware) plus one ``[vessel]`` table that only the SIL reads:

    [vessel]
    name = "supply76"                  # the name scenarios use: vessel = "supply76"
    title = "..."                      # one line for reports
    data = "supply76"                  # the SIL's coefficient tables: sil/holdfast_sil/data/vessels/<data>/
    [vessel.geometry]                  # main dimensions and load coefficients (coeffs.ShipGeometry fields)
    L_m = 76.2 ...

``config/holdfast.toml`` is the paper's ship; it has no ``[vessel]`` table and its tables are the shipped
``data/*.csv`` (coeffs.GEOM). Other ships live in ``config/vessels/<name>.toml``; ``holdfast-sil coeffs --vessel
NAME`` writes their tables from their geometry (a test checks the shipped files still match).
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import coeffs, waves
from . import config as cfgmod

VESSEL_DIR = cfgmod.REPO / "config" / "vessels"
DATA_DIR = coeffs.DATA / "vessels"
#: the table names a vessel's data directory holds (written by write_data, read by environment and waves)
DATA_FILES = ("wind_coeffs.csv", "current_coeffs.csv", "wave_drift_freq.csv", "wave_drift_dir.csv", waves.RAO_FILE)


class VesselError(ValueError):
    """A vessel file is missing or malformed."""


@dataclass(frozen=True)
class VesselInfo:
    """What the SIL world needs of a vessel beyond the controller configuration."""

    name: str
    title: str
    config_path: Path
    geom: coeffs.ShipGeometry
    data_dir: Path

    @property
    def is_paper(self) -> bool:
        return self.config_path.resolve() == cfgmod.DEFAULT_CONFIG.resolve()


PAPER = VesselInfo(name="paper", title="Zhang et al. (2022) section 4 ship (57.6 m, four 65 kN azimuths)",
                   config_path=cfgmod.DEFAULT_CONFIG, geom=coeffs.GEOM, data_dir=coeffs.DATA)


def vessel_path(name: str) -> Path:
    """config/vessels/NAME.toml, a path to a vessel file, or "paper" (config/holdfast.toml)."""
    if name in ("paper", "", "holdfast"):
        return cfgmod.DEFAULT_CONFIG
    p = Path(name)
    if p.suffix == ".toml":
        if p.exists():
            return p
        raise VesselError(f"vessel file {name!r} does not exist")
    cand = VESSEL_DIR / f"{name}.toml"
    if cand.exists():
        return cand
    avail = ", ".join(["paper"] + sorted(q.stem for q in VESSEL_DIR.glob("*.toml")))
    raise VesselError(f"no vessel {name!r} (available: {avail})")


def load_info(name_or_path: str | Path) -> VesselInfo:
    """The [vessel] table of a vessel file (the paper's ship when the file has none)."""
    path = vessel_path(str(name_or_path))
    try:
        with open(path, "rb") as fh:
            raw = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise VesselError(f"{path}: not valid TOML ({exc})") from exc
    tab = raw.get(cfgmod.VESSEL_KEY)
    if tab is None:
        if path.resolve() != cfgmod.DEFAULT_CONFIG.resolve():
            raise VesselError(f"{path}: a vessel file needs a [vessel] table (name, title, data, [vessel.geometry])")
        return PAPER
    if not isinstance(tab, dict):
        raise VesselError(f"{path}: [vessel] must be a table")
    unknown = set(tab) - {"name", "title", "data", "geometry", "sources"}
    if unknown:
        raise VesselError(f"{path}: [vessel] has unknown keys {sorted(unknown)}")
    try:
        name = str(tab["name"])
        data = str(tab["data"])
        gtab = dict(tab["geometry"])
    except (KeyError, TypeError, ValueError) as exc:
        raise VesselError(f"{path}: [vessel] needs name, data and a [vessel.geometry] table ({exc})") from exc
    fields = {f.name for f in dataclasses.fields(coeffs.ShipGeometry)}
    if set(gtab) != fields:
        raise VesselError(f"{path}: [vessel.geometry] must give exactly {', '.join(sorted(fields))} "
                          f"(missing {sorted(fields - set(gtab))}, unknown {sorted(set(gtab) - fields)})")
    for k, v in gtab.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0.0:
            raise VesselError(f"{path}: vessel.geometry.{k} = {v!r}: expected a number > 0")
    if not data or "/" in data or data.startswith("."):
        raise VesselError(f"{path}: vessel.data = {data!r}: expected a directory name under data/vessels/")
    geom = coeffs.ShipGeometry(**{k: float(v) for k, v in gtab.items()})
    return VesselInfo(name=name, title=str(tab.get("title", name)), config_path=path, geom=geom,
                      data_dir=DATA_DIR / data)


def tables(info: VesselInfo) -> dict[str, Any]:
    """The coefficient tables of a vessel computed from its geometry (coeffs.py, waves.py models)."""
    if info.is_paper:
        return {**coeffs.tables(), waves.RAO_FILE: waves.rao_table()}
    return {
        "wind_coeffs.csv": coeffs.wind_table(info.geom),
        "current_coeffs.csv": coeffs.current_table(info.geom),
        "wave_drift_freq.csv": coeffs.drift_freq_table(info.geom),
        "wave_drift_dir.csv": coeffs.drift_dir_table(),
        waves.RAO_FILE: waves.rao_table(info.geom),
    }


def check_data(info: VesselInfo) -> list[str]:
    """Names of the vessel's shipped tables that are missing or differ from their models (rtol 1e-8)."""
    bad = []
    for name, arr in tables(info).items():
        path = info.data_dir / name
        if not path.exists() or not np.allclose(coeffs.read_table(name, info.data_dir), arr, rtol=1e-8, atol=1e-12):
            bad.append(name)
    return bad


def write_data(info: VesselInfo) -> list[Path]:
    """Write a vessel's coefficient tables into its data directory (the paper's: coeffs.write_data)."""
    if info.is_paper:
        return coeffs.write_data() + [waves.write_rao()]
    info.data_dir.mkdir(parents=True, exist_ok=True)
    out = []
    g = info.geom
    for name, arr in tables(info).items():
        if name == waves.RAO_FILE:
            head = waves.RAO_HEADER.split("\n")
        else:
            head = coeffs.HEADERS[name].split("\n")
        note = (f"Vessel {info.name} ({info.config_path.name}): L = {g.L_m:g} m, B = {g.B_m:g} m, T = {g.T_m:g} m, "
                f"A_F = {g.A_F_m2:g} m^2, A_L = {g.A_L_m2:g} m^2; the models of coeffs.py / waves.py on this "
                "geometry (the first lines below describe the paper ship's table of the same name).")
        lines = [f"# {note}"] + [f"# {h}" for h in head[:-1]] + [head[-1]]
        lines += [",".join(f"{v:.9g}" for v in row) for row in arr]
        path = info.data_dir / name
        path.write_text("\n".join(lines) + "\n")
        out.append(path)
    return out
