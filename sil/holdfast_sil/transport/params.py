"""Node parameters that turn a node's built-in configuration into a run's controller configuration.

``holdfastd`` and the board image run the configuration they were built from (config/holdfast.toml unless built
with ``VESSEL=...``); a scenario that differs from it reaches them the way an operator's changes do, as node
parameters (firmware/node/dp_node_param.c, docs/node.md "Parameters"): given at start-up (``--param``) or over
MAVLink before the first tick. :func:`params_for` maps each differing path of the configuration to its parameter
and refuses a difference no parameter expresses.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..link import LinkError

_AXES = ("X", "Y", "N")


def _vec(path: str, name: str) -> dict[str, str]:
    return {f"{path}[{i}]": f"{name}_{a}" for i, a in enumerate(_AXES)}


#: configuration path -> node parameter (the paths the seagoing and bias scenarios change; extend as needed)
PARAM_OF_PATH: dict[str, str] = {
    **_vec("ads.K_chi", "ADS_KCHI"), **_vec("law.K_chi", "ADS_KCHI"),
    "alloc.f_bias_N": "ALC_FBIAS", "alloc.U_bias": "ALC_UBIAS", "alloc.bias_util_on": "ALC_BIAS_ON",
    "alloc.bias_util_off": "ALC_BIAS_OFF", "alloc.Q_pow": "ALC_QPOW", "alloc.T_hold_s": "ALC_THOLD",
    **{f"alloc.alpha_bias_rad[{i}]": f"THR{i + 1}_ABIAS" for i in range(8)},
    "obs.kind": "OBS_KIND", "law.kind": "LAW_KIND", "ads.enable": "ADS_ENABLE",
    **_vec("law.pid_Kp", "PID_KP"), **_vec("law.pid_Ki", "PID_KI"), **_vec("law.pid_Kd", "PID_KD"),
    "law.pid_ff": "PID_FF",
    "nav.mode": "EST_MODE", **_vec("nav.omega0_rad_s", "EST_W0"), **_vec("nav.omega_c_rad_s", "EST_WC"),
    **_vec("nav.k3", "EST_K3"), **_vec("nav.k4", "EST_K4"), **_vec("nav.lambda", "EST_LAM"),
    **_vec("nav.zeta_n", "EST_ZETA"), **_vec("nav.T_b_s", "EST_TB"), "nav.explicit_gains": "EST_EXPL",
    **_vec("nav.K11", "EST_K11"), **_vec("nav.K12", "EST_K12"), **_vec("nav.K2", "EST_K2"),
    "nav.gate_pos_m": "EST_GATE_POS", "nav.gate_pos_rate_m_s": "EST_GATE_PRATE", "nav.gate_hdg_rad": "EST_GATE_HDG",
    "nav.gate_hdg_rate_rad_s": "EST_GATE_HRATE", "nav.reacq_n": "EST_REACQ_N", "nav.corr_dt_max_s": "EST_CORR_DT",
    "nav.lag_max_s": "EST_LAG_MAX", "nav.stale_pos_s": "EST_STALE_POS", "nav.stale_hdg_s": "EST_STALE_HDG",
}

#: set after every other parameter: switching the estimator on validates its whole set at once (dp_nav_check),
#: so the order of the wave-model writes before it does not matter (in MEASURED mode they are not judged)
LAST = ("EST_MODE",)


def _number(value: Any) -> float:
    """A flattened configuration value as the parameter's number (enums: ("enum", NAME, value))."""
    if isinstance(value, tuple) and len(value) == 3 and value[0] == "enum":
        return float(value[2])
    return float(value)


def params_for(ctrl_cfg: dict[str, Any], built_from: Path, what: str) -> dict[str, float]:
    """Parameters, in the order to set them, that turn the configuration of ``built_from`` into ctrl_cfg;
    LinkError naming the differences no parameter sets (``what``: the target, for the message)."""
    from .. import config as cfgmod
    from .daemon import config_differences
    flat = dict(cfgmod.flatten(ctrl_cfg))
    out: dict[str, float] = {}
    bad = []
    for path in config_differences(ctrl_cfg, built_from):
        name = PARAM_OF_PATH.get(path)
        if name is None:
            bad.append(path)
        else:
            out[name] = _number(flat[path])
    if bad:
        raise LinkError(f"{what} runs its built-in configuration ({built_from.name}); this run differs in "
                        + ", ".join(bad[:8]) + ("..." if len(bad) > 8 else "") + ", which no node parameter sets")
    return ordered(out)


def ordered(params: dict[str, float]) -> dict[str, float]:
    """params with the LAST ones moved to the end (the order a node applies them in)."""
    return {**{k: v for k, v in params.items() if k not in LAST}, **{k: params[k] for k in LAST if k in params}}
