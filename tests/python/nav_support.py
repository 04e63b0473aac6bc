"""Shared by the estimator's stability-check tests (test_nav_gain_trial.py, test_nav_vel.py): a compiled core's
model and nav configuration built from numpy values, and the verdict of its dp_nav_check."""

from __future__ import annotations

from typing import Any

import numpy as np


def core_model(core: Any, M: np.ndarray, D: np.ndarray) -> Any:
    """A dp_model_t * of the core with M and D (M^-1 computed by dp_model_init)."""
    m = core.ffi.new("dp_model_t *")
    for r in range(3):
        for c in range(3):
            m.M[r][c], m.D[r][c] = float(M[r, c]), float(D[r, c])
    assert core.lib.dp_model_init(m) == core.lib.DP_OK
    return m


def nav_check(core: Any, cfg: dict[str, Any], model: Any, dt: float) -> int:
    """dp_nav_check's status for the WAVE_FILTER configuration cfg (dp_nav_cfg_t field names)."""
    c = core.ffi.new("dp_nav_cfg_t *")
    c.mode = core.lib.DP_NAV_MODE_WAVE_FILTER
    for k, v in cfg.items():
        setattr(c, k, v)
    return int(core.lib.dp_nav_check(c, model, dt))
