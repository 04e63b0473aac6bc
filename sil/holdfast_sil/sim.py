"""The closed loop: ship (eq. 1) + sea (eq. 45) + thrusters around the compiled controller.

One control period dt (config dt_s, 0.1 s) per iteration:
  1. measure eta, nu and, in section 4.2 runs, the thrusters' actual thrust and azimuth. With ideal sensors (the
     paper, every paper scenario) eta, nu are the true low-frequency (LF) state of eq. (1). With realistic sensors
     ([sensors] ideal = false, D-SEA-2) the sensors measure the LF state plus the first-order wave motion
     (waves.py, D-SEA-1, never fed back into the hull) and the controller gets, by [controller] nav:
       "measured"    (DP_NAV_MODE_MEASURED): the latest measurement as eta and the velocity sensor, or the
                     finite difference of the measurements, as nu (sensors.RawFeed, "raw-fed", D-SEA-3);
       "wave_filter" (DP_NAV_MODE_WAVE_FILTER): the latest measurement as eta with dp_ctrl_in_t.meas_flags
                     marking the fresh samples (DP_MEAS_POS/HDG/VEL); the core's estimator does the rest;
  2. ControllerLink.exchange -> dp_ctrl_step (observer, law, ADS, allocator) -> commands;
  3. n_sub = physics_hz * dt physics steps of h = dt / n_sub: hull RK4 with tau_T held over each physics step
     (section 4.2: tau_T = B(alpha) f of the thruster model, which then moves toward its commands; section 4.1:
     tau_T = tau_c, held over the whole control period) and the environment evaluated at every RK4 stage.

Every step's controller input and output structs are copied (one memcpy each) into preallocated buffers and
decoded into numpy arrays after the run.
"""

from __future__ import annotations

import math
import time
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from .angles import wrap_pi
from .environment import Environment, NoEnvironment
from .link import ControllerLink, make_link, struct_dtype
from .plant import make_plant
from .record import Recorder
from .scenario import Scenario
from .sensors import RawFeed, Reading, Sensors
from .thrusters import Thrusters
from .vessel import Vessel
from .waves import WaveMotion

#: dp_ctrl_in_t.meas_flags bits (firmware/core/dp_ctrl.h)
DP_MEAS_POS = 1 << 0
DP_MEAS_HDG = 1 << 1
DP_MEAS_VEL = 1 << 2


@dataclass
class Result:
    """Time histories of one run (one row per control step, sampled at the start of the period)."""

    scenario: Scenario
    t: np.ndarray
    eta: np.ndarray            # true pose, m, m, rad (psi unwrapped)
    nu: np.ndarray
    d: np.ndarray              # true environmental load at t, body axes, N, N, N m
    tau_hull: np.ndarray       # thruster force acting on the hull at t, body axes
    f_act: np.ndarray          # actual thrust, N
    alpha_act: np.ndarray      # actual azimuth, rad
    out: dict[str, np.ndarray]  # decoded dp_ctrl_out_t fields
    status: np.ndarray         # dp_status_t per step
    wall_s: float
    counters: dict[str, int] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    eta_wf: np.ndarray | None = None   # first-order wave motion, earth frame [dN m, dE m, dpsi rad] (None: off)
    nu_wf: np.ndarray | None = None    # its velocity, body axes

    @property
    def eta_d(self) -> np.ndarray:
        return np.asarray(self.scenario.eta_d)

    def error(self) -> np.ndarray:
        """e_eta = eta - eta_d (eq. 25) from the true state, e_psi wrapped to [-pi, pi), rad."""
        e = self.eta - self.eta_d
        e[:, 2] = wrap_pi(e[:, 2])
        return e


def wave_filter_unavailable(variant: str = "double") -> str | None:
    """Why controller.nav = "wave_filter" cannot run with this build (None: it can): the core needs
    dp_ctrl_cfg_t.nav and dp_ctrl_in_t.meas_flags, the configuration schema the nav.mode key."""
    from . import config as cfgmod
    from .link import load_core
    ffi = load_core(variant).ffi
    have_in = {name for name, _ in ffi.typeof("dp_ctrl_in_t").fields}
    have_cfg = {name for name, _ in ffi.typeof("dp_ctrl_cfg_t").fields}
    missing = [w for w, ok in (("dp_ctrl_in_t.meas_flags", "meas_flags" in have_in),
                               ("dp_ctrl_cfg_t.nav", "nav" in have_cfg),
                               ("config key nav.mode", "nav.mode" in cfgmod.ENUMS or "nav.mode" in cfgmod.INTS))
               if not ok]
    return None if not missing else "the core's navigation estimator is not in this build (missing: " + \
        ", ".join(missing) + ")"


def node_lag_params(scn: Scenario) -> dict[str, float]:
    """Node parameters that give a node running the estimator the latencies of this scenario's sensors
    (EST_LAG_POS_MS, EST_LAG_HDG_MS; docs/node.md), rounded up to the control period as the sensors deliver them;
    none for the paper's sensors or MEASURED mode."""
    if scn.nav != "wave_filter" or scn.sensors.ideal:
        return {}
    dt = scn.dt_s

    def ms(latency_s: float) -> float:
        return 1000.0 * dt * math.ceil(latency_s / dt - 1e-9)

    return {"EST_LAG_POS_MS": ms(scn.sensors.gnss.latency_s), "EST_LAG_HDG_MS": ms(scn.sensors.gyro.latency_s)}


def run(scn: Scenario, link: ControllerLink | None = None, variant: str = "double", progress: bool = False,
        record: Path | None = None, transport: str = "inproc") -> Result:
    """Run one scenario to its end and return the time histories."""
    n_thr = len(scn.specs)
    own_link = link is None
    if link is None:
        from .link import TRANSPORTS
        wire = transport in TRANSPORTS and TRANSPORTS[transport].wire
        lags = node_lag_params(scn) if wire else {}
        link = make_link(transport, scn.ctrl_cfg, n_thr, variant, **({"node_params": lags} if lags else {}))
    recorder = Recorder(record, n_thr, ctrl_cfg=scn.ctrl_cfg) if record is not None else None
    try:
        # One BLAS thread: the run's only BLAS calls are the environment's small products (2048 x n_wave by
        # n_wave x 3), which a BLAS thread pool splits and then spins on, taking the core from the run's own
        # loop (a 500 s Case 2 run: 0.48 s wall with OpenBLAS's default pool on 2 cores, 0.24 s with one
        # thread; the same bits, docs/capability.md "Speed").
        with threadpool_limits(limits=1, user_api="blas"):
            return _run(scn, link, progress, recorder)
    finally:
        if recorder is not None:
            recorder.close()
        if own_link:
            link.close()


def _run(scn: Scenario, link: ControllerLink, progress: bool, recorder: Recorder | None) -> Result:
    dt = scn.dt_s
    n_sub = scn.n_sub
    h = dt / n_sub
    n_steps = int(round(scn.duration_s / dt)) + 1
    n_thr = len(scn.specs)
    t_wall0 = time.perf_counter()
    env: Environment | NoEnvironment
    if scn.sea.enabled:
        env = Environment(scn.sea, scn.duration_s + 2 * dt, h / 2.0, scn.seed, scn.vessel.geom,
                          scn.vessel.data_dir)
    else:
        env = NoEnvironment()
    wm = None
    if scn.waves_enabled and isinstance(env, Environment):
        wm = WaveMotion.from_environment(env, scn.rao_scale, scn.rao_file)
    ideal = scn.sensors.ideal
    wave_filter = scn.nav == "wave_filter"
    sens = None if ideal else Sensors(scn.sensors, dt, scn.duration_s, scn.seed)
    raw = RawFeed()
    if wave_filter:
        nav_cfg = scn.ctrl_cfg.get("nav")
        if not hasattr(link.last_in, "meas_flags") or not isinstance(nav_cfg, dict) or "mode" not in nav_cfg:
            raise RuntimeError(f"{scn.name}: controller.nav = 'wave_filter' needs the core's navigation estimator "
                               "(dp_ctrl_cfg_t.nav.mode, dp_ctrl_in_t.meas_flags) and the nav.mode key of the "
                               "configuration schema; this build has "
                               + ("meas_flags but no nav.mode key" if hasattr(link.last_in, "meas_flags")
                                  else "neither"))
        from .link import InProcessLink
        if not isinstance(link, InProcessLink):
            if not hasattr(link, "nav_samples"):
                raise RuntimeError(f"{scn.name}: controller.nav = 'wave_filter' needs a link that sends nav as "
                                   f"the sensors deliver it; {type(link).__name__} does not (docs/sil.md, At sea)")
            # over a wire the node runs the estimator: the world sends each sample once, as it is delivered, and
            # the node flags it (docs/node.md, "The navigation estimator in the node")
            link.nav_samples = True
    wf_log = np.zeros((n_steps, 6)) if wm is not None else None
    ship = Vessel(scn.ctrl_cfg["model"]["M"], scn.ctrl_cfg["model"]["D"], scn.eta0, scn.nu0)
    thr = Thrusters(specs=scn.specs, faults=scn.faults, f=list(scn.f0), alpha=list(scn.alpha0))
    use_thr = scn.apply == "thrusters"
    pl = make_plant(ship, thr, env)  # C when built (bit-identical), else the Python objects (plant.py)
    eta_d = list(scn.eta_d)
    zeros = [0.0] * n_thr

    ffi = link.core.ffi
    in_sz = ffi.sizeof("dp_ctrl_in_t")
    out_sz = ffi.sizeof("dp_ctrl_out_t")
    buf_in = bytearray(in_sz * n_steps)
    buf_out = bytearray(out_sz * n_steps)
    mv_in = memoryview(buf_in)
    mv_out = memoryview(buf_out)
    src_in = ffi.buffer(link.last_in)
    src_out = ffi.buffer(link.last_out)
    ncol = 1 + 3 + 3 + 3 + 3 + 2 * n_thr
    log_rows = array("d")  # one row of ncol per step, appended; numpy (n_steps, ncol) after the run
    status = np.zeros(n_steps, dtype=np.int32)
    cout = link.last_out

    bar = None
    if progress:
        from tqdm import tqdm  # type: ignore[import-untyped,unused-ignore]
        bar = tqdm(total=n_steps, desc=scn.name, unit="step", leave=False, mininterval=0.5)
    # bumpless engage (what the node does when DP is switched on): xi = nu (= 0 = the paper's xi(0)), chi = 0,
    # previous command = thruster feedback (matters only when the thrusters start turned or running)
    # thruster feedback: the model's own lists (updated in place), or zeros when tau_c acts directly (4.1)
    f_fb, a_fb = (pl.f, pl.alpha) if use_thr else (zeros, zeros)

    def total(t: float, eta: list[float], nu: list[float]) -> tuple[list[float], list[float], list[float],
                                                                      list[float]]:
        """LF state + first-order wave motion: (eta_tot, nu_tot, eta_wf, nu_wf)."""
        if wm is None:
            return eta, nu, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        ew, vw = wm.at(t, eta[2])
        return ([eta[0] + ew[0], eta[1] + ew[1], eta[2] + ew[2]], [nu[0] + vw[0], nu[1] + vw[1], nu[2] + vw[2]],
                ew, vw)

    def nav_input(rd: Reading, t_k: float) -> tuple[list[float], list[float], int]:
        """Controller eta, nu and meas_flags from what the sensors delivered at t_k; in WAVE_FILTER mode also
        dp_ctrl_in_t.pos_lag_s / hdg_lag_s: the age t_k - t_sample of each fresh sample (the sensor latency
        rounded up to the control grid), 0 for a kind without a fresh sample (not read by the core)."""
        if not wave_filter:
            e_in, n_in = raw(rd)
            return e_in, n_in, 0
        if rd.pos is None or rd.psi is None:
            raise RuntimeError("no GNSS fix or heading delivered at engage (priming failed)")
        flags = (DP_MEAS_POS if rd.fresh_pos else 0) | (DP_MEAS_HDG if rd.fresh_hdg else 0)
        lags[0] = max(0.0, t_k - rd.pos_t) if rd.fresh_pos else 0.0
        lags[1] = max(0.0, t_k - rd.psi_t) if rd.fresh_hdg else 0.0
        n_in = [0.0, 0.0, 0.0]
        if rd.nu is not None:
            n_in = [rd.nu[0], rd.nu[1], rd.nu[2]]
            flags |= DP_MEAS_VEL if rd.fresh_vel else 0
        return [rd.pos[0], rd.pos[1], rd.psi], n_in, flags

    lags = [0.0, 0.0]  # pos_lag_s, hdg_lag_s of this step's fresh samples (WAVE_FILTER)
    first: tuple[list[float], list[float], int] | None = None
    if sens is not None:
        e0, n0 = list(ship.eta), list(ship.nu)
        sens.prime(lambda ts: total(ts, e0, n0)[:2])
        first = nav_input(sens.step(0, *total(0.0, ship.eta, ship.nu)[:2]), 0.0)
        # the engage takes position and heading, not a velocity sensor's sample: that is the hull's total velocity,
        # the wave velocity in it (0.2-0.3 m/s in Case 2's sea), and dp_nav_reset would take it for the LF velocity
        # (D-NAV-4; with a log flagged here the passive PID lost 2 deg of heading in 6 of 20 seas). The node's
        # engage never flags one either. A velocity-aided estimator takes the sample as a measurement from step 0.
        eta_e, nu_e, flags_e = first[0], first[1], first[2] & ~DP_MEAS_VEL
    elif wave_filter:
        eta_e, nu_e, flags_e = ship.eta, ship.nu, DP_MEAS_POS | DP_MEAS_HDG | DP_MEAS_VEL
    else:
        eta_e, nu_e, flags_e = ship.eta, ship.nu, 0
    if wave_filter:
        link.last_in.meas_flags = flags_e
        link.last_in.pos_lag_s, link.last_in.hdg_lag_s = lags
    lags0 = list(lags)
    st = link.engage(eta_e, nu_e, eta_d, f_fb, a_fb, thr.avail_mask(0.0))
    if st != 0:
        raise RuntimeError(f"dp_ctrl_reset refused the initial state (status {st})")
    t = 0.0
    for k in range(n_steps):
        t = k * dt
        pl.t = t
        pl.apply_faults(t)
        eta = pl.eta()
        nu = pl.nu()
        if wm is not None or sens is not None:
            eta_t, nu_t, ew, vw = total(t, eta, nu)
            if wf_log is not None:
                wf_log[k] = (*ew, *vw)
            if sens is None:
                eta_in, nu_in, flags = eta, nu, DP_MEAS_POS | DP_MEAS_HDG | DP_MEAS_VEL
            elif k == 0 and first is not None:
                eta_in, nu_in, flags = first
                lags[:] = lags0
            else:
                eta_in, nu_in, flags = nav_input(sens.step(k, eta_t, nu_t), t)
            if wave_filter:
                link.last_in.meas_flags = flags
                link.last_in.pos_lag_s, link.last_in.hdg_lag_s = lags
            st = link.exchange(eta_in, nu_in, eta_d, f_fb, a_fb, thr.avail_mask(t))
        else:
            if wave_filter:
                link.last_in.meas_flags = DP_MEAS_POS | DP_MEAS_HDG | DP_MEAS_VEL
            st = link.exchange(eta, nu, eta_d, f_fb, a_fb, thr.avail_mask(t))
        status[k] = st
        off = k * in_sz
        mv_in[off:off + in_sz] = src_in
        off = k * out_sz
        mv_out[off:off + out_sz] = src_out
        if recorder is not None:
            recorder.append(link.last_in, cout)
        dk = pl.load(t, eta[2])
        if use_thr:
            tau0 = pl.tau()
        else:
            tc = cout.tau_c
            tau0 = (tc[0], tc[1], tc[2])
        log_rows.extend((t, *eta, *nu, *dk, *tau0, *pl.f_list(), *pl.alpha_list()))
        if k == n_steps - 1:
            break
        # n_sub physics steps: tau_T = B(alpha) f held over each (4.2), or tau_c over the period (4.1)
        pl.period(n_sub, h, use_thr, tau0, cout.f_cmd_N, cout.alpha_cmd_rad)
        if bar is not None and k % 200 == 0:
            bar.update(200 if k else 1)
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - t_wall0

    log = np.frombuffer(log_rows, dtype=np.float64).reshape(n_steps, ncol)
    dto = struct_dtype(ffi, "dp_ctrl_out_t")
    outs = np.frombuffer(bytes(buf_out), dtype=dto)
    out = {name: np.array(outs[name], dtype=float) for name in (dto.names or ())}
    for name in ("f_cmd_N", "alpha_cmd_rad"):
        out[name] = out[name][:, :n_thr]
    counters = link.counters()
    if sens is not None:
        counters.update({f"sensor_{k}": v for k, v in sens.counters().items()})
    c = 1
    res = Result(scenario=scn, t=log[:, 0], eta=log[:, c:c + 3], nu=log[:, c + 3:c + 6], d=log[:, c + 6:c + 9],
                 tau_hull=log[:, c + 9:c + 12], f_act=log[:, c + 12:c + 12 + n_thr],
                 alpha_act=log[:, c + 12 + n_thr:c + 12 + 2 * n_thr], out=out, status=status, wall_s=wall,
                 counters=counters, info={"n_sub": n_sub, "h_s": h, "dt_s": dt, "in_dtype_size": in_sz,
                                          "thr_saturated_steps": pl.n_saturated,
                                          "sensors": "ideal" if ideal else "realistic", "nav": scn.nav,
                                          "waves": wm is not None})
    if wf_log is not None:
        res.eta_wf = wf_log[:, :3]
        res.nu_wf = wf_log[:, 3:]
    res.info["inputs"] = np.frombuffer(bytes(buf_in), dtype=struct_dtype(ffi, "dp_ctrl_in_t"))
    return res

