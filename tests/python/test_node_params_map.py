"""The SIL's map from controller configuration paths to node parameters (sil/holdfast_sil/transport/params.py),
by which holdfastd and the board image get a scenario's configuration, against the node's own table
(firmware/node/dp_node_param.c) and against the node itself: each mapped parameter, written to a node, changes
exactly the configuration field the map names."""

from __future__ import annotations

import copy
import re
from pathlib import Path
from typing import Any

import pytest
from holdfast_sil import config as cfgmod
from holdfast_sil.config import _parse_path
from holdfast_sil.transport.node import NodeCore
from holdfast_sil.transport.params import PARAM_OF_PATH, params_for

REPO = Path(__file__).resolve().parents[2]
TABLE = (REPO / "firmware" / "node" / "dp_node_param.c").read_text()


def _table_paths() -> dict[str, str]:
    """name -> ctrl.* path of every row of the C table (thruster macros expanded for THR1)."""
    out: dict[str, str] = {}
    for m in re.finditer(r'\bP\("([A-Z_0-9]+)",\s*PT_\w+,\s*[\w|]+,\s*ctrl\.([\w.\[\]]+)', TABLE):
        out[m.group(1)] = m.group(2)
    for m in re.finditer(r'\bPR\("([A-Z_0-9]+)",\s*ctrl\.([\w.\[\]]+)', TABLE):
        out[m.group(1)] = m.group(2)
    for m in re.finditer(r'\bPV3\("([A-Z_0-9]+)",\s*ctrl\.([\w.\[\]]+)', TABLE):
        for i, a in enumerate("XYN"):
            out[f"{m.group(1)}_{a}"] = f"{m.group(2)}[{i}]"
    thr = r'P[R]?\("THR" #i "_([A-Z]+)",(?:\s*PT_\w+,\s*\w+,)?\s*ctrl\.([\w.]+)\[i - 1\]([\w.]*)'
    for m in re.finditer(thr, TABLE):
        out[f"THR1_{m.group(1)}"] = f"{m.group(2)}[0]{m.group(3)}"
    return out


def test_every_controller_parameter_of_the_node_is_mapped_to_its_field() -> None:
    table = _table_paths()
    assert len(table) > 100
    mapped = {name: path for path, name in PARAM_OF_PATH.items() if not path.startswith("law.K_chi")}
    missing = sorted(set(table) - set(mapped) - {k for k in table if k.startswith("THR") and k[3] != "1"})
    assert not missing, missing
    wrong = {k: (table[k], mapped[k]) for k in table if k in mapped and table[k] != mapped[k]}
    assert not wrong, wrong


def _get(obj: Any, keys: list[Any]) -> Any:
    for k in keys:
        obj = obj[k] if isinstance(k, int) else (obj[k] if isinstance(obj, dict) else getattr(obj, k))
    return obj


def _set(cfg: dict[str, Any], keys: list[Any], value: Any) -> None:
    obj = cfg
    for k in keys[:-1]:
        obj = obj[k]
    obj[keys[-1]] = value


@pytest.mark.parametrize("path", ["alloc.max_iter", "conseq.n_iter", "law.K1[2]", "nav.omega0_rad_s[1]",
                                  "alloc.thr[3].df_up_N_s", "alloc.alpha_bias_rad[2]", "obs.L_d[0]"])
def test_a_mapped_parameter_sets_the_field_it_names(path: str) -> None:
    """A one-field change of the configuration is one parameter write (params_for); written to a node built
    with the default configuration (dp_node_param_set), it moves that field of the node's controller
    configuration to the new value (float32) and leaves every other field as it was."""
    base = cfgmod.load(cfgmod.DEFAULT_CONFIG)
    keys = _parse_path(path)
    v0 = _get(base, keys)
    v1: Any = int(v0) - 1 if isinstance(v0, int) and not isinstance(v0, bool) else float(v0) * 0.9 + 0.01
    changed = copy.deepcopy(base)
    _set(changed, keys, v1)
    params = params_for(changed, cfgmod.DEFAULT_CONFIG, "the node")
    assert list(params) == [PARAM_OF_PATH[path]]
    ref = NodeCore(None, 1000, "double", datum=None)
    node = NodeCore(None, 1000, "double", datum=None, params=params)
    assert float(_get(node.node.cfg.ctrl, keys)) == pytest.approx(float(v1), rel=1e-6)
    differ = [p for p, _ in cfgmod.flatten(base) if _get(node.node.cfg.ctrl, _parse_path(p)) != _get(ref.node.cfg.ctrl,
                                                                                             _parse_path(p))]
    assert differ == [path]
