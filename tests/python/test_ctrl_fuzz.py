"""Property tests of the control step (dp_ctrl.h) over random, adversarial and non-finite inputs and configurations.

Driven through the cffi modules (float32 target arithmetic and the double reference build). Each property is the
header's contract, checked independently of the firmware's own code:

* an accepted step returns finite commands that meet every thruster limit of eq. (44): f in [f_min, f_max] (0 when
  unavailable) within the rate limits of f_prev (a rate step toward the range when f_prev lies outside it,
  D-ALLOC-3), |alpha - alpha_prev|
  within the slew limit, alpha in [-pi, pi); tau_c finite and within tau_max; every telemetry field finite; every
  internal state finite;
* a rejected step (DP_ERR_NANINF / DP_ERR_RANGE) holds the previous command and changes no byte of the controller
  state except its own rejection counter;
* dp_ctrl_init accepts only configurations inside the documented ranges; for any configuration it accepts, the
  properties above hold.
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any

import pytest
from holdfast_sil.angles import wrap_pi
from holdfast_sil.link import load_core
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

# dp_ctrl.h: DP_CTRL_FLAG_* (macros do not survive the preprocessed cdef)
FLAG_REJECTED = 1 << 0
FLAG_UPD_REJECTED = 1 << 5
N_THR = 4
PI = math.pi

SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# ---- value strategies ------------------------------------------------------------------------------------------

NONFINITE = st.sampled_from([math.nan, math.inf, -math.inf])
EXTREME = st.sampled_from([0.0, -0.0, 1e-45, -1e-45, 1e-38, 3.0e38, -3.0e38, 1e30, -1e30, 1e12, -1e12, 1e5, -1e5])


def real(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Mostly plausible values in [lo, hi], sometimes extreme or non-finite."""
    plausible = st.floats(lo, hi, allow_nan=False, allow_infinity=False)
    # one_of draws its branches about equally often: plausible values 4 times in 6
    return st.one_of(plausible, plausible, plausible, plausible, EXTREME, NONFINITE)


def clean(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def step_input(draw: Any) -> dict[str, Any]:
    """One step's inputs: clean (every value plausible) two times in three, else adversarial element by element."""
    r = clean if draw(st.integers(0, 2)) > 0 else real

    def v(lo: float, hi: float, n: int = 3) -> list[float]:
        return draw(st.lists(r(lo, hi), min_size=n, max_size=n))

    return {
        "eta": v(-60.0, 60.0),
        "nu": v(-3.0, 3.0),
        "eta_d": v(-50.0, 50.0),
        "eta_d_dot": [0.0, 0.0, 0.0] if draw(st.booleans()) else v(-1.0, 1.0),
        "eta_d_ddot": [0.0, 0.0, 0.0] if draw(st.booleans()) else v(-0.5, 0.5),
        # None: ideal thrusters (feedback = the previous command)
        "f_fb": None if draw(st.booleans()) else v(-1e4, 1.2e5, N_THR),
        "alpha_fb": None if draw(st.booleans()) else v(-10.0, 10.0, N_THR),
        "mask": draw(st.one_of(st.just(0xF), st.integers(0, 0xFFFFFFFF))),
    }


# ---- helpers ---------------------------------------------------------------------------------------------------


def new_ctrl(core: ModuleType, tweak: Any = None) -> tuple[Any, Any, int]:
    ffi, lib = core.ffi, core.lib
    cfg = ffi.new("dp_ctrl_cfg_t *")
    lib.dp_ctrl_default_cfg(cfg)
    if tweak is not None:
        tweak(cfg)
    ctrl = ffi.new("dp_ctrl_t *")
    return ctrl, cfg, lib.dp_ctrl_init(ctrl, cfg)


def fill_in(core: ModuleType, ctrl: Any, d: dict[str, Any]) -> Any:
    inp = core.ffi.new("dp_ctrl_in_t *")
    for k in ("eta", "nu", "eta_d", "eta_d_dot", "eta_d_ddot"):
        for i in range(3):
            setattr_item(inp, k, i, d[k][i])
    n = ctrl.alloc.cfg.n_thr if ctrl.alloc_enable else 0
    for i in range(n):
        # None: ideal thrusters (feedback = the previous command)
        inp.f_fb_N[i] = ctrl.f_cmd_prev_N[i] if d["f_fb"] is None else d["f_fb"][i]
        inp.alpha_fb_rad[i] = ctrl.alpha_cmd_prev_rad[i] if d["alpha_fb"] is None else d["alpha_fb"][i]
    inp.avail_mask = d["mask"]
    return inp


def setattr_item(obj: Any, field: str, i: int, v: float) -> None:
    getattr(obj, field)[i] = v


def finite(*vals: float) -> bool:
    return all(math.isfinite(float(v)) for v in vals)


def state_vectors(ctrl: Any) -> list[float]:
    """Every real-valued state the step carries from one period to the next."""
    out: list[float] = []
    for v in (ctrl.obs.xi, ctrl.obs.L_hat, ctrl.ads.chi, ctrl.law.int_sgn, ctrl.law.phi_prev, ctrl.law.phi_dot_filt,
              ctrl.law.tau_s, ctrl.law.nitsm_int, ctrl.tau_c_prev):
        out.extend(v[i] for i in range(3))
    n = ctrl.alloc.cfg.n_thr if ctrl.alloc_enable else 0
    out.extend(ctrl.alloc.f_prev_N[i] for i in range(n))
    out.extend(ctrl.alloc.alpha_prev_rad[i] for i in range(n))
    out.extend(ctrl.alloc.z_prev[i] for i in range(2 * n))
    return out


def check_step(core: ModuleType, ctrl: Any, inp: Any) -> int:
    """One dp_ctrl_step with every property of the module docstring asserted. Returns the status."""
    ffi, lib = core.ffi, core.lib
    out = ffi.new("dp_ctrl_out_t *")
    before = bytes(ffi.buffer(ctrl))
    n = ctrl.alloc.cfg.n_thr if ctrl.alloc_enable else 0
    f_prev = [ctrl.f_cmd_prev_N[i] for i in range(n)]
    a_prev = [ctrl.alpha_cmd_prev_rad[i] for i in range(n)]
    rej0 = (ctrl.n_rej_naninf, ctrl.n_rej_range)
    st_ = lib.dp_ctrl_step(ctrl, inp, out)

    if st_ in (lib.DP_ERR_NANINF, lib.DP_ERR_RANGE):
        assert out.flags & FLAG_REJECTED
        # exactly one rejection counter moved, and nothing else in the state
        rej1 = (ctrl.n_rej_naninf, ctrl.n_rej_range)
        assert rej1 == ((rej0[0] + 1, rej0[1]) if st_ == lib.DP_ERR_NANINF else (rej0[0], rej0[1] + 1))
        probe = ffi.new("dp_ctrl_t *")
        ffi.memmove(probe, before, len(before))
        probe.n_rej_naninf, probe.n_rej_range = rej1
        assert bytes(ffi.buffer(probe)) == bytes(ffi.buffer(ctrl)), "rejected step changed the state"
        for i in range(n):
            assert out.f_cmd_N[i] == f_prev[i] and out.alpha_cmd_rad[i] == a_prev[i]
        return st_

    assert st_ == lib.DP_OK, st_
    assert not out.flags & FLAG_REJECTED
    tel = [out.tau_c, out.tau_T, out.tau_alloc, out.d_hat, out.L_hat, out.s_do, out.s_v, out.chi, out.e_eta,
           out.e_v, out.e_v_tilde]
    assert finite(*(v[i] for v in tel for i in range(3))), "non-finite telemetry"
    assert finite(*state_vectors(ctrl)), "non-finite controller state"
    for i in range(3):
        assert abs(out.tau_c[i]) <= ctrl.law.cfg.tau_max[i]
    mask = inp.avail_mask
    cfg = ctrl.alloc.cfg
    dt = cfg.dt_s
    for i in range(n):
        t = cfg.thr[i]
        f, a = out.f_cmd_N[i], out.alpha_cmd_rad[i]
        assert finite(f, a)
        assert -PI <= a < PI
        if not (mask >> i) & 1:
            assert f == 0.0
            assert a == a_prev[i]
            continue
        tol_f = 1e-5 * t.f_max_N
        # eq. (44): magnitude range within the rate window; when the window misses the range (f_prev below f_min
        # after init or an outage, or above a lowered f_max), one rate step toward it (D-ALLOC-3), never a jump
        up, dn = f_prev[i] + t.df_up_N_s * dt, f_prev[i] - t.df_dn_N_s * dt
        lo, hi = max(t.f_min_N, dn), min(t.f_max_N, up)
        if hi < lo:
            lo = hi = min(t.f_min_N, up) if f_prev[i] < t.f_min_N else max(t.f_max_N, dn)
        assert lo - tol_f <= f <= hi + tol_f
        assert abs(wrap_pi(a - a_prev[i])) <= t.dalpha_max_rad_s * dt * (1.0 + 1e-5) + 1e-6
    return st_


# ---- properties ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("variant", ["float", "double"])
@SETTINGS
@given(steps=st.lists(step_input(), min_size=1, max_size=25), engage=st.booleans())
def test_step_random_inputs_default_cfg(variant: str, steps: list[dict[str, Any]], engage: bool) -> None:
    core = load_core(variant)
    ctrl, _, st0 = new_ctrl(core)
    assert st0 == core.lib.DP_OK
    if engage:
        rs = core.lib.dp_ctrl_reset(ctrl, fill_in(core, ctrl, steps[0]))
        assert rs in (core.lib.DP_OK, core.lib.DP_ERR_NANINF, core.lib.DP_ERR_RANGE)
    for d in steps:
        check_step(core, ctrl, fill_in(core, ctrl, d))


def logu(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Log-uniform in [lo, hi] (lo > 0), plus both ends."""
    return st.one_of(st.just(lo), st.just(hi),
                     st.floats(math.log10(lo), math.log10(hi)).map(lambda e: min(max(10.0 ** e, lo), hi)))


@st.composite
def cfg_overrides(draw: Any) -> dict[str, Any]:
    """Configuration fields across (and a little beyond) their documented ranges."""
    g = draw
    expo = st.one_of(st.just(1.0), st.floats(0.05, 1.0))
    return {
        "obs.kind": g(st.integers(0, 2)), "obs.r": g(expo), "obs.eps0": g(logu(1e-3, 1e12)),
        "obs.L_d": g(logu(1.0, 1e9)), "obs.K0": g(logu(1e-3, 1e3)), "obs.L_hat_max": g(logu(1.0, 1e12)),
        "law.kind": g(st.integers(0, 2)), "law.phidot_mode": g(st.integers(0, 2)),
        "law.theta_mode": g(st.integers(0, 2)), "law.nitsm_sign": g(st.integers(0, 1)),
        "law.r1": g(expo), "law.r2": g(expo), "law.rho": g(expo),
        "law.K1": g(logu(1e-3, 100.0)), "law.K2": g(logu(1e-3, 100.0)), "law.eps1": g(logu(1e-3, 100.0)),
        "law.eps2": g(logu(1e-3, 100.0)), "law.lambda": g(logu(1e-3, 100.0)),
        "law.tau_max": g(logu(1.0, 1e12)), "law.int_max": g(logu(1e-3, 1e12)),
        "law.phidot_delta": g(logu(1e-9, 10.0)), "law.theta_delta": g(logu(1e-9, 10.0)),
        "law.nitsm_k": g(logu(1e-3, 100.0)),
        "ads.enable": g(st.integers(0, 1)), "ads.K_chi": g(logu(1e-3, 1e3)), "ads.chi_max": g(logu(1e-3, 1e3)),
        "alloc.W": g(logu(1e-3, 1e9)), "alloc.Q": g(logu(1e-3, 1e6)), "alloc.U": g(logu(1e-3, 1e6)),
        "alloc.max_iter": g(st.integers(1, 64)),
        "limits.pos_err_max_m": g(logu(1.0, 1e5)), "limits.speed_max_m_s": g(logu(0.1, 100.0)),
        "limits.yaw_rate_max_rad_s": g(logu(0.01, 10.0)),
    }


def apply_overrides(cfg: Any, o: dict[str, Any]) -> None:
    for key, v in o.items():
        sect, field = key.split(".")
        obj = getattr(cfg, sect)
        if field == "nitsm_k":
            for k in ("nitsm_k1", "nitsm_k2", "nitsm_k3", "nitsm_k4"):
                for i in range(3):
                    getattr(obj, k)[i] = v
        elif field in ("W",):
            for i in range(3):
                obj.W[i] = v
        elif field in ("Q", "U"):
            for i in range(N_THR):
                getattr(obj, field)[i] = v
        elif isinstance(v, int) or field in ("r", "r1", "r2", "rho") or key.startswith("limits."):
            setattr(obj, field, v)
        else:
            for i in range(3):
                getattr(obj, field)[i] = v


@pytest.mark.parametrize("variant", ["float", "double"])
@SETTINGS
@given(o=cfg_overrides(), data=st.data())
def test_step_random_accepted_configurations(variant: str, o: dict[str, Any], data: st.DataObject) -> None:
    core = load_core(variant)
    lib = core.lib
    ctrl, cfg, st0 = new_ctrl(core, lambda c: apply_overrides(c, o))
    assert st0 in (lib.DP_OK, lib.DP_ERR_INVAL, lib.DP_ERR_RANGE)
    assume(st0 == lib.DP_OK)
    # the steps are drawn only for an accepted configuration (drawing them costs most of the test's time, and
    # the float build refuses about 70 % of the drawn configurations)
    steps = data.draw(st.lists(step_input(), min_size=10, max_size=20), label="steps")
    for d in steps:
        check_step(core, ctrl, fill_in(core, ctrl, d))


# ---- init ranges: each documented bound refused (the holes this review closed) ----------------------------------


def _set3(name: str, v: float) -> Any:
    def f(c: Any) -> None:
        sect, field = name.split(".")
        for i in range(3):
            getattr(getattr(c, sect), field)[i] = v
    return f


BAD_CFG = [
    ("limits.pos_err_max_m > 1e5", lambda c: setattr(c.limits, "pos_err_max_m", 2e5), "DP_ERR_INVAL"),
    ("limits.speed_max_m_s > 100", lambda c: setattr(c.limits, "speed_max_m_s", 101.0), "DP_ERR_INVAL"),
    ("limits.yaw_rate_max_rad_s > 10", lambda c: setattr(c.limits, "yaw_rate_max_rad_s", 11.0), "DP_ERR_INVAL"),
    ("limits.angle_max_rad > 1e5", lambda c: setattr(c.limits, "angle_max_rad", 2e5), "DP_ERR_INVAL"),
    ("model.M[0][0] < 1", lambda c: c.model.M[0].__setitem__(0, 0.5), "DP_ERR_RANGE"),
    ("model.M[2][2] > 1e13", lambda c: c.model.M[2].__setitem__(2, 2e13), "DP_ERR_RANGE"),
    ("model.D[1][2] > 1e13", lambda c: c.model.D[1].__setitem__(2, -2e13), "DP_ERR_RANGE"),
    ("law.tau_max > 1e12", _set3("law.tau_max", 2e12), "DP_ERR_INVAL"),
    ("law.int_max > 1e12", _set3("law.int_max", 2e12), "DP_ERR_INVAL"),
    ("obs.L_hat_max > 1e12", _set3("obs.L_hat_max", 2e12), "DP_ERR_INVAL"),
    ("alloc.f_ref_N > 1e7", lambda c: setattr(c.alloc, "f_ref_N", 2e7), "DP_ERR_INVAL"),
    ("alloc.l_ref_m > 1e3", lambda c: setattr(c.alloc, "l_ref_m", 2e3), "DP_ERR_INVAL"),
    # D-OBS-6: r = 1 with dt eps0 / M_11 = 6e4 made xi diverge to Inf, then NaN, in about 10 steps
    ("obs: dt eps0 M^-1 > 1 (r = 1)", lambda c: (setattr(c.obs, "r", 1.0), _set3("obs.eps0", 1e12)(c)),
     "DP_ERR_INVAL"),
    ("obs: dt eps0 M^-1 > 1 (r = 0.6)", lambda c: _set3("obs.eps0", 2.0e7)(c), "DP_ERR_INVAL"),
]


@pytest.mark.parametrize("name,tweak,status", BAD_CFG, ids=[b[0] for b in BAD_CFG])
def test_init_refuses_out_of_range(core: ModuleType, name: str, tweak: Any, status: str) -> None:
    _, _, st0 = new_ctrl(core, tweak)
    assert st0 == getattr(core.lib, status), name


def test_init_accepts_observer_step_at_the_bound(core: ModuleType) -> None:
    # dt eps0_1 / M_11 = 0.1 * 1.6e7 / 1.610242e6 = 0.99 <= 1: accepted
    _, _, st0 = new_ctrl(core, _set3("obs.eps0", 1.6e7))
    assert st0 == core.lib.DP_OK


def test_setpoint_acceleration_and_reset_are_range_checked(core: ModuleType) -> None:
    lib = core.lib
    ctrl, _, st0 = new_ctrl(core)
    assert st0 == lib.DP_OK
    d = {"eta": [5.0, -3.0, 0.1], "nu": [0.0] * 3, "eta_d": [0.0] * 3, "eta_d_dot": [0.0] * 3,
         "eta_d_ddot": [0.0] * 3, "f_fb": None, "alpha_fb": None, "mask": 0xF}
    assert check_step(core, ctrl, fill_in(core, ctrl, d)) == lib.DP_OK
    # speed_max 20 m/s, dt 0.1 s: |x_d_ddot| above 200 m/s^2 is refused; just below it is accepted
    d["eta_d_ddot"] = [1e30, 0.0, 0.0]
    assert check_step(core, ctrl, fill_in(core, ctrl, d)) == lib.DP_ERR_RANGE
    d["eta_d_ddot"] = [0.0, 0.0, 10.5]
    assert check_step(core, ctrl, fill_in(core, ctrl, d)) == lib.DP_ERR_RANGE
    d["eta_d_ddot"] = [199.0, 0.0, 0.0]
    assert check_step(core, ctrl, fill_in(core, ctrl, d)) == lib.DP_OK
    # dp_ctrl_reset validates like the step: an out-of-range nu changes nothing
    d["eta_d_ddot"] = [0.0] * 3
    d["nu"] = [50.0, 0.0, 0.0]
    before = bytes(core.ffi.buffer(ctrl))
    assert lib.dp_ctrl_reset(ctrl, fill_in(core, ctrl, d)) == lib.DP_ERR_RANGE
    assert bytes(core.ffi.buffer(ctrl)) == before


# ---- module guards: a non-finite new state is refused, not stored (deterministic regressions) -------------------


def _model(core: ModuleType) -> Any:
    cfg = core.ffi.new("dp_ctrl_cfg_t *")
    core.lib.dp_ctrl_default_cfg(cfg)
    m = core.ffi.new("dp_model_t *")
    m.M, m.D = cfg.model.M, cfg.model.D
    assert core.lib.dp_model_init(m) == core.lib.DP_OK
    return m


def test_observer_refuses_divergent_euler_step(core: ModuleType) -> None:
    """dp_obs_init alone accepts r = 1, eps0 = 1e12 (the step bound needs dt: dp_ctrl_init refuses it, D-OBS-6).
    The explicit step then grows s_do by dt eps0 / M_11 = 6.2e4 per period: the update must refuse the step whose
    xi or L_hat would not be finite instead of storing Inf / NaN."""
    ffi, lib = core.ffi, core.lib
    m = _model(core)
    for kind in (lib.DP_OBS_SMDO, lib.DP_OBS_ADO):
        cfg = ffi.new("dp_obs_cfg_t *")
        cfg.kind, cfg.r = kind, 1.0
        cfg.L_d, cfg.eps0, cfg.K0 = [1.3e4, 2e3, 1e4], [1e12] * 3, [1.5] * 3
        cfg.L_hat0, cfg.L_hat_max = [0.0] * 3, [1e12] * 3
        obs = ffi.new("dp_obs_t *")
        assert lib.dp_obs_init(obs, cfg, m) == lib.DP_OK
        nu, tau = ffi.new("dp_real_t[3]", [0.5, -0.2, 0.01]), ffi.new("dp_real_t[3]", [1e4, 0.0, 0.0])
        for _ in range(200):  # float overflows after about 8 steps, double after about 65
            held = [obs.xi[i] for i in range(3)] + [obs.L_hat[i] for i in range(3)]
            n_rej = obs.n_rejected
            lib.dp_obs_update(obs, nu, tau, 0.1)
            now = [obs.xi[i] for i in range(3)] + [obs.L_hat[i] for i in range(3)]
            assert finite(*now)
            if obs.n_rejected != n_rej:
                assert now == held  # refused: nothing moved
        assert obs.n_rejected > 0  # it did diverge, and was caught


def test_ads_refuses_overflowing_step(core: ModuleType) -> None:
    """tau_T - tau_c overflowing to Inf gives Inf - Inf = NaN in the M^-1 mat-vec; the clamp of D-ADS-1 lets NaN
    through, so the step must be refused (chi unchanged, n_rejected counted)."""
    ffi, lib = core.ffi, core.lib
    m = _model(core)
    cfg = ffi.new("dp_ads_cfg_t *")
    cfg.enable, cfg.K_chi, cfg.chi_max = 1, [0.58, 0.45, 0.25], [2.0, 2.0, 0.2]
    ads = ffi.new("dp_ads_t *")
    assert lib.dp_ads_init(ads, cfg, m) == lib.DP_OK
    big = 3.0e38 if core is load_core("float") else 1.7e308
    lib.dp_ads_update(ads, ffi.new("dp_real_t[3]", [1e5, 0.0, 0.0]), ffi.new("dp_real_t[3]", [0.0] * 3), 0.1)
    chi = [ads.chi[i] for i in range(3)]
    assert chi[0] > 0.0 and ads.n_rejected == 0
    lib.dp_ads_update(ads, ffi.new("dp_real_t[3]", [big, -big, big]), ffi.new("dp_real_t[3]", [-big, big, -big]),
                      0.1)
    assert [ads.chi[i] for i in range(3)] == chi
    assert ads.n_rejected == 1
