"""Online consequence analysis (firmware/core/dp_conseq.c) against an independent reference.

The reference is scipy's linprog on the problem (C-1) of docs/equations.md in its scaling form: max s such that
s tau is a sum of forces of the available thrusters, each azimuth thruster's disk |f_i| <= f_max replaced by a
regular polygon with P vertices, once inscribed (capability underestimated: utilisation u_in >= u*) and once
circumscribed (u_out <= u*). The C bracket [lo, up] must lie in [u_out, u_in] widened by its own tolerance, and
its upper bound (what the firmware reports) must be within 1 % of u*.
Plus the step through dp_ctrl_step: the analysis observes only (commands bit-identical with it on or off), the
alarm rises for a load beyond a failure's reach and clears with hysteresis, and a short SIL run in calm water
raises no alarm.
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any

import numpy as np
import pytest
from holdfast_sil import scenario, sim
from scipy.optimize import linprog

N_POLY = 128


def _acfg(core: ModuleType, kinds: list[tuple[str, float, float, float, float, float]]) -> Any:
    """An allocator config: (kind, x, y, alpha_fixed, f_min, f_max) per thruster, on the defaults."""
    cfg = core.ffi.new("dp_ctrl_cfg_t *")
    core.lib.dp_ctrl_default_cfg(cfg)
    a = cfg.alloc
    a.n_thr = len(kinds)
    for i, (kind, x, y, al, fmin, fmax) in enumerate(kinds):
        t = a.thr[i]
        t.kind = {"AZIMUTH": 0, "AZIMUTH_REV": 1, "TUNNEL": 2}[kind]
        t.x_m, t.y_m, t.alpha_fixed_rad, t.f_min_N, t.f_max_N = x, y, al, fmin, fmax
        t.n_sectors = 0
    return cfg


def _ref_util(kinds: list[tuple[str, float, float, float, float, float]], mask: int, tau: np.ndarray,
              inscribed: bool) -> float:
    """1 / max s: s tau = sum of thruster forces in the polygonised reach sets (linprog, HiGHS)."""
    cols: list[np.ndarray] = []
    groups: list[tuple[int, int]] = []
    r_scale = 1.0 if inscribed else 1.0 / math.cos(math.pi / N_POLY)
    for i, (kind, x, y, al, fmin, fmax) in enumerate(kinds):
        if not (mask >> i) & 1:
            continue
        start = len(cols)
        if kind == "TUNNEL":
            b = np.array([math.cos(al), math.sin(al), x * math.sin(al) - y * math.cos(al)])
            cols += [fmax * b, fmin * b]
        else:
            r = max(fmax, -fmin) if kind == "AZIMUTH_REV" else fmax
            for th in np.arange(N_POLY) * 2 * math.pi / N_POLY:
                fx, fy = r * r_scale * math.cos(th), r * r_scale * math.sin(th)
                cols.append(np.array([fx, fy, x * fy - y * fx]))
        groups.append((start, len(cols)))
    nv = len(cols)
    if nv == 0:
        return math.inf
    a_eq = np.zeros((3, nv + 1))
    a_eq[:, :nv] = np.array(cols).T
    a_eq[:, nv] = -tau
    a_ub = np.zeros((len(groups), nv + 1))
    for j, (s0, s1) in enumerate(groups):
        a_ub[j, s0:s1] = 1.0
    c = np.zeros(nv + 1)
    c[-1] = -1.0
    res = linprog(c, A_ub=a_ub, b_ub=np.ones(len(groups)), A_eq=a_eq, b_eq=np.zeros(3),
                  bounds=[(0, None)] * (nv + 1), method="highs")
    assert res.status in (0, 3), res.message
    if res.status == 3:  # unbounded s: tau = 0 direction only
        return 0.0
    s = float(res.x[-1])
    return math.inf if s <= 1e-12 else 1.0 / s


REF_SHIP = [("AZIMUTH", 23.0, -7.0, 0.0, 0.0, 65e3), ("AZIMUTH", 23.0, 7.0, 0.0, 0.0, 65e3),
            ("AZIMUTH", -23.0, -7.0, 0.0, 0.0, 65e3), ("AZIMUTH", -23.0, 7.0, 0.0, 0.0, 65e3)]
MIXED = [("TUNNEL", 30.0, 0.0, math.pi / 2, -40e3, 50e3), ("TUNNEL", 26.0, 0.0, math.pi / 2, -50e3, 50e3),
         ("AZIMUTH_REV", -25.0, -6.0, 0.0, -30e3, 60e3), ("AZIMUTH", -25.0, 6.0, 0.0, 0.0, 60e3),
         ("AZIMUTH", 0.0, 0.0, 0.0, 0.0, 20e3)]


def _c_util(core: ModuleType, cfg: Any, mask: int, tau: np.ndarray, n_iter: int = 64) -> tuple[float, float]:
    lo = core.ffi.new("dp_real_t *")
    up = core.ffi.new("dp_real_t *")
    t = core.ffi.new("dp_vec3_t", [float(v) for v in tau])
    assert core.lib.dp_conseq_util(core.ffi.addressof(cfg.alloc), mask, t, n_iter, lo, up) == 0
    return float(lo[0]), float(up[0])


@pytest.mark.parametrize("ship", ["ref", "mixed"])
def test_utilisation_matches_linprog(core: ModuleType, ship: str) -> None:
    kinds = REF_SHIP if ship == "ref" else MIXED
    cfg = _acfg(core, kinds)
    n = len(kinds)
    rng = np.random.default_rng(14)
    tol = 2e-3 if core.ffi.sizeof("dp_real_t") == 8 else 5e-3
    checked = 0
    for trial in range(40):
        tau = rng.normal(size=3) * np.array([6e4, 6e4, 2.5e6])
        mask = (1 << n) - 1
        if trial % 4:  # a single failure (the analysis's case); every 4th: the intact set
            mask &= ~(1 << int(rng.integers(n)))
        u_in = _ref_util(kinds, mask, tau, inscribed=True)
        u_out = _ref_util(kinds, mask, tau, inscribed=False)
        lo, up = _c_util(core, cfg, mask, tau)
        assert u_out <= u_in * (1 + 1e-9)
        assert lo <= up * (1 + 1e-6)
        # the certified bracket contains the true u*, which lies in [u_out, u_in]
        assert lo <= u_in * (1 + tol), (trial, lo, up, u_out, u_in)
        assert up >= u_out * (1 - tol), (trial, lo, up, u_out, u_in)
        # 64 iterations close the bracket: the reported value is u* within 1 %
        assert up <= u_in * 1.01, (trial, lo, up, u_out, u_in)
        checked += 1
    assert checked == 40


def test_degenerate_sets(core: ModuleType) -> None:
    cfg = _acfg(core, REF_SHIP)
    umax = float(core.lib.DP_CONSEQ_UTIL_MAX) if hasattr(core.lib, "DP_CONSEQ_UTIL_MAX") else 100.0
    tau = np.array([3e4, 1e4, 2e5])
    assert _c_util(core, cfg, 0b1111, np.zeros(3)) == (0.0, 0.0)
    assert _c_util(core, cfg, 0, tau)[1] == pytest.approx(umax)       # nothing left
    assert _c_util(core, cfg, 0b0001, tau)[1] == pytest.approx(umax)  # one azimuth: rank 2, cannot hold 3 DOF
    lo = core.ffi.new("dp_real_t *")
    up = core.ffi.new("dp_real_t *")
    bad = core.ffi.new("dp_vec3_t", [math.nan, 0.0, 0.0])
    assert core.lib.dp_conseq_util(core.ffi.addressof(cfg.alloc), 15, bad, 8, lo, up) == -2
    assert core.lib.dp_conseq_util(core.ffi.addressof(cfg.alloc), 15, bad, 0, lo, up) == -1


def test_observes_only(core: ModuleType) -> None:
    """Commands, states and every pre-existing output field are bit-identical with the analysis on or off."""
    outs = {}
    for enable in (0, 1):
        cfg = core.ffi.new("dp_ctrl_cfg_t *")
        core.lib.dp_ctrl_default_cfg(cfg)
        cfg.conseq.enable = enable
        st = core.ffi.new("dp_ctrl_t *")
        assert core.lib.dp_ctrl_init(st, cfg) == 0
        inp = core.ffi.new("dp_ctrl_in_t *")
        inp.avail_mask = 0b1111
        inp.eta = [3.0, -2.0, 0.05]
        out = core.ffi.new("dp_ctrl_out_t *")
        rows = []
        for _k in range(300):
            assert core.lib.dp_ctrl_step(st, inp, out) == 0
            rows.append((list(out.f_cmd_N), list(out.alpha_cmd_rad), list(out.tau_c), list(out.d_hat),
                         list(out.chi), out.flags, out.alloc_iter))
            for i in range(4):
                inp.f_fb_N[i] = out.f_cmd_N[i]
                inp.alpha_fb_rad[i] = out.alpha_cmd_rad[i]
        outs[enable] = rows
        if enable:
            assert out.conseq_worst != 0xFF and out.conseq_util > 0.0
        else:
            assert out.conseq_worst == 0xFF and out.conseq_util == 0.0
    assert outs[0] == outs[1]


def test_alarm_hysteresis_and_round_robin(core: ModuleType) -> None:
    """Drive dp_conseq_step directly with d_hat: rises above util_on, holds inside the band, clears below util_off."""
    cfg = core.ffi.new("dp_ctrl_cfg_t *")
    core.lib.dp_ctrl_default_cfg(cfg)
    c = cfg.conseq
    c.enable, c.tau_f_s, c.margin, c.util_on, c.util_off, c.n_iter, c.iter_case = 1, 1.0, 0.0, 1.0, 0.8, 4, 24
    cs = core.ffi.new("dp_conseq_t *")
    assert core.lib.dp_conseq_init(cs, core.ffi.addressof(c), 0.1) == 0
    out = core.ffi.new("dp_conseq_out_t *")
    core.lib.dp_conseq_set_thrusters(cs, core.ffi.addressof(cfg.alloc))
    # the worst single failure for a pure sway load: reference via dp_conseq_util at 64 iterations
    d_unit = np.array([0.0, -1.0, 0.0])  # environment pushes to port: thrusters push to starboard

    def worst_for(scale: float) -> float:
        return max(_c_util(core, cfg, 0b1111 & ~(1 << k), -d_unit * scale)[1] for k in range(4))

    u1 = worst_for(1e5)
    levels = [0.5 / u1 * 1e5, 1.2 / u1 * 1e5, 0.9 / u1 * 1e5, 0.6 / u1 * 1e5]
    alarms = []
    for lvl in levels:
        d = core.ffi.new("dp_vec3_t", [float(v) for v in d_unit * lvl])
        for _ in range(400):  # 40 s: 40 filter time constants, many sweeps
            core.lib.dp_conseq_step(cs, d, 0b1111, out)
        alarms.append(out.alarm)
        assert out.util_worst == pytest.approx(worst_for(lvl), rel=2e-3)
        assert out.util_worst_lo <= out.util_worst
        assert out.worst in range(4)
    assert alarms == [0, 1, 1, 0]
    assert cs.n_alarm == 1
    # a real failure of the worst thruster restarts the sweep with the remaining set (no failure of it is counted)
    worst = out.worst
    d = core.ffi.new("dp_vec3_t", [float(v) for v in d_unit * levels[0]])
    for _ in range(200):
        core.lib.dp_conseq_step(cs, d, 0b1111 & ~(1 << worst), out)
    assert out.worst != worst
    assert out.util_now == pytest.approx(_c_util(core, cfg, 0b1111 & ~(1 << worst), -d_unit * levels[0])[1],
                                         rel=2e-3)
    # bad configurations are refused and change nothing
    before = core.ffi.buffer(cs)[:]
    for field, val in (("tau_f_s", 0.01), ("util_off", 1.5), ("n_iter", 0), ("iter_case", 2), ("margin", -0.1),
                       ("tau_f_s", math.nan), ("enable", 2)):
        bad = core.ffi.new("dp_conseq_cfg_t *", c)
        setattr(bad, field, val)
        assert core.lib.dp_conseq_retune(cs, bad) in (-1, -2), field
    assert core.ffi.buffer(cs)[:] == before


def test_sil_calm_no_alarm() -> None:
    """Calm water, intact vessel, 120 s of the holdfast default: the analysis runs and never alarms."""
    scn = scenario.load_scenario("case2-ftc-ado-ads-kchi-half", {"duration_s": 120.0, "sea": {"case": "none"}})
    res = sim.run(scn)
    assert np.all(res.out["conseq_alarm"] == 0)
    assert np.all(res.out["conseq_worst"][-100:] != 0xFF)
    assert float(res.out["conseq_util"][-1]) < 0.5


def test_sil_growing_weather_alarm_before_loss() -> None:
    """scenarios/conseq-growing (cut at 950 s): the alarm rises, naming T4, while the intact vessel still holds
    within 2 m; conseq-growing-fail-early (cut at 800 s): T4 failed before any alarm, the vessel holds."""
    scn = scenario.load_scenario("conseq-growing", {"duration_s": 950.0})
    res = sim.run(scn)
    e = res.error()
    rad = np.hypot(e[:, 0], e[:, 1])
    on = np.nonzero(res.out["conseq_alarm"] > 0)[0]
    assert len(on) > 0, "no consequence alarm in growing weather"
    k = int(on[0])
    assert 600.0 < res.t[k] < 950.0
    assert int(res.out["conseq_worst"][k]) == 3
    assert rad[:k + 1].max() < 2.0
    scn = scenario.load_scenario("conseq-growing-fail-early", {"duration_s": 800.0})
    res = sim.run(scn)
    e = res.error()
    rad = np.hypot(e[:, 0], e[:, 1])
    before = res.t < 650.0
    assert np.all(res.out["conseq_alarm"][before] == 0)
    assert rad.max() < 5.0
