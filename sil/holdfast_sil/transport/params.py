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


#: parameter -> configuration path of its scalar field (firmware/node/dp_node_param.c, the ctrl.* rows)
_SCALAR = {
    "OBS_KIND": "obs.kind", "OBS_R": "obs.r",
    "LAW_KIND": "law.kind", "LAW_PHIDOT": "law.phidot_mode", "LAW_THETA": "law.theta_mode", "LAW_R1": "law.r1",
    "LAW_RHO": "law.rho", "LAW_R2": "law.r2", "PID_FF": "law.pid_ff",
    "ADS_ENABLE": "ads.enable",
    "ALC_ENABLE": "alloc_enable", "ALC_N_THR": "alloc.n_thr", "ALC_MAX_ITER": "alloc.max_iter",
    "ALC_FTURN": "alloc.f_turn_N", "ALC_FREF": "alloc.f_ref_N", "ALC_LREF": "alloc.l_ref_m",
    "ALC_FBIAS": "alloc.f_bias_N", "ALC_UBIAS": "alloc.U_bias", "ALC_BIAS_ON": "alloc.bias_util_on",
    "ALC_BIAS_OFF": "alloc.bias_util_off", "ALC_QPOW": "alloc.Q_pow", "ALC_THOLD": "alloc.T_hold_s",
    "LIM_POS_ERR": "limits.pos_err_max_m", "LIM_SPEED": "limits.speed_max_m_s",
    "LIM_YAWRATE": "limits.yaw_rate_max_rad_s",
    "CSQ_ENABLE": "conseq.enable", "CSQ_TAU": "conseq.tau_f_s", "CSQ_MARGIN": "conseq.margin",
    "CSQ_UTIL_ON": "conseq.util_on", "CSQ_UTIL_OFF": "conseq.util_off", "CSQ_NITER": "conseq.n_iter",
    "CSQ_ITCASE": "conseq.iter_case",
    "EST_MODE": "nav.mode", "EST_EXPL": "nav.explicit_gains", "EST_REACQ_N": "nav.reacq_n",
    "EST_GATE_POS": "nav.gate_pos_m", "EST_GATE_PRATE": "nav.gate_pos_rate_m_s", "EST_GATE_HDG": "nav.gate_hdg_rad",
    "EST_GATE_HRATE": "nav.gate_hdg_rate_rad_s", "EST_CORR_DT": "nav.corr_dt_max_s", "EST_LAG_MAX": "nav.lag_max_s",
    "EST_STALE_POS": "nav.stale_pos_s", "EST_STALE_HDG": "nav.stale_hdg_s",
}
#: parameter prefix -> configuration path of its 3-vector (suffixes _X, _Y, _N)
_VEC = {
    "OBS_LD": "obs.L_d", "OBS_EPS0": "obs.eps0", "OBS_K0": "obs.K0", "OBS_LMAX": "obs.L_hat_max",
    "LAW_K1": "law.K1", "LAW_EPS1": "law.eps1", "LAW_LAM": "law.lambda", "LAW_K2": "law.K2", "LAW_EPS2": "law.eps2",
    "LAW_TAUMAX": "law.tau_max", "NIT_K1": "law.nitsm_k1", "NIT_K2": "law.nitsm_k2", "NIT_K3": "law.nitsm_k3",
    "NIT_K4": "law.nitsm_k4", "LAW_INTMAX": "law.int_max", "PID_KP": "law.pid_Kp", "PID_KI": "law.pid_Ki",
    "PID_KD": "law.pid_Kd", "ADS_KCHI": "ads.K_chi", "ADS_CHIMAX": "ads.chi_max", "ALC_W": "alloc.W",
    "EST_W0": "nav.omega0_rad_s", "EST_WC": "nav.omega_c_rad_s", "EST_K3": "nav.k3", "EST_K4": "nav.k4",
    "EST_LAM": "nav.lambda", "EST_ZETA": "nav.zeta_n", "EST_TB": "nav.T_b_s", "EST_K11": "nav.K11",
    "EST_K12": "nav.K12", "EST_K2": "nav.K2",
}
#: per thruster k (1-based): parameter suffix -> configuration path with {i} = k - 1
_THR = {
    "X": "alloc.thr[{i}].x_m", "Y": "alloc.thr[{i}].y_m", "FMIN": "alloc.thr[{i}].f_min_N",
    "FMAX": "alloc.thr[{i}].f_max_N", "DFUP": "alloc.thr[{i}].df_up_N_s", "DFDN": "alloc.thr[{i}].df_dn_N_s",
    "DAMAX": "alloc.thr[{i}].dalpha_max_rad_s", "Q": "alloc.Q[{i}]", "U": "alloc.U[{i}]",
    "KIND": "alloc.thr[{i}].kind", "AFIX": "alloc.thr[{i}].alpha_fixed_rad", "ABIAS": "alloc.alpha_bias_rad[{i}]",
}
N_THR_MAX = 8

#: configuration path -> node parameter: every controller field with a parameter (tested against the C table,
#: tests/python/test_node_params_map.py); "law.K_chi" is the older name of ads.K_chi in scenario files
PARAM_OF_PATH: dict[str, str] = {
    **{path: name for name, path in _SCALAR.items()},
    **{k: v for pre, path in _VEC.items() for k, v in _vec(path, pre).items()},
    **_vec("law.K_chi", "ADS_KCHI"),
    **{path.format(i=k - 1): f"THR{k}_{suf}" for k in range(1, N_THR_MAX + 1) for suf, path in _THR.items()},
}

#: set after every other parameter: switching the estimator on validates its whole set at once (dp_nav_check),
#: so the order of the wave-model writes before it does not matter (in MEASURED mode they are not judged)
LAST = ("EST_MODE",)


def _number(value: Any) -> float:
    """A flattened configuration value as the parameter's number (enums: ("enum", NAME, value))."""
    if isinstance(value, tuple) and len(value) == 3 and value[0] == "enum":
        return float(value[2])
    return float(value)


def config_differences(ctrl_cfg: dict[str, Any], built_from: Path) -> list[str]:
    """Paths where ctrl_cfg differs from the configuration of the vessel file ``built_from`` (floats within a
    relative 1e-9 count as equal)."""
    from .. import config as cfgmod
    ref = dict(cfgmod.flatten(cfgmod.load(built_from)))
    out = []
    for path, value in cfgmod.flatten(ctrl_cfg):
        r = ref.get(path)
        if isinstance(value, float) and isinstance(r, float):
            if abs(value - r) > 1e-9 * max(1.0, abs(r)):
                out.append(path)
        elif value != r:
            out.append(path)
    return out


def params_for(ctrl_cfg: dict[str, Any], built_from: Path, what: str) -> dict[str, float]:
    """Parameters, in the order to set them, that turn the configuration of ``built_from`` into ctrl_cfg;
    LinkError naming the differences no parameter sets (``what``: the target, for the message)."""
    from .. import config as cfgmod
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
