"""The ship's sensors: GNSS position, gyrocompass heading and an optional velocity sensor (D-SEA-2).

What they measure is the hull's total motion: the low-frequency state of eq. (1) plus the first-order wave motion
of ``waves.py``. Each sensor samples on its own grid t_s = m / rate_hz (a whole number of control periods) and
delivers each sample ``latency_s`` later, at the first control step at or after t_s + latency_s (the latency is
quantised up to the control period). Every random number is drawn before the run from its own seeded stream
(``numpy.random.SeedSequence([seed, stream])``, independent of the environment's), so a run is repeatable.

GNSS (antenna at the body origin; earth frame N, E):
    p_meas(t_s) = p(t_s) + b(t_s) + w(t_s) + jump(t_s)
    w ~ N(0, noise_m^2) per axis, white
    b: first-order Gauss-Markov per axis, stationary std bias_sigma_m, correlation time bias_tau_s:
       b_{m+1} = a b_m + bias_sigma_m sqrt(1 - a^2) n_m,  a = exp(-T_s / bias_tau_s),  b_0 ~ N(0, bias_sigma_m^2)
    dropouts: [[t0, t1], ...] windows (scenario time, s) in which no fix is produced
    frozen:   [[t0, t1], ...] windows in which the receiver repeats its last fix with fresh time stamps (stuck)
    invalid:  [[t0, t1], ...] windows in which the fixes are NaN (an invalid fix passed on, for the refusal paths)
    jumps:    [{t_s, duration_s, offset_m = [dN, dE]}]: every fix sampled in [t_s, t_s + duration_s) is offset;
              duration_s = 0 offsets the one fix at or after t_s (a single outlier)
Gyrocompass: psi_meas = wrap(psi + w + b), w ~ N(0, noise_deg^2), b Gauss-Markov (bias_sigma_deg, bias_tau_s),
    wrapped to [-pi, pi); frozen and invalid windows as for the GNSS. All windows are half-open [t0, t1) in the
    sample time; where they overlap, dropout wins over invalid over frozen.
Velocity sensor (off by default): nu_meas = nu + b_v + w, w ~ N(0, diag(noise_m_s^2, noise_m_s^2, noise_deg_s^2)),
    body axes (a Doppler log plus rate gyro); b_v: Gauss-Markov in surge and sway (bias_sigma_m_s, bias_tau_s; off
    by default), the log's slowly varying error; dropouts as for the GNSS (a log that loses bottom lock).

Before t = 0 the ship waits for DP at its initial state, so the first samples (t_s < 0, back to one latency
plus one period) measure the initial LF pose plus the wave motion at t_s: at engage every sensor has delivered.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .angles import wrap_pi

#: seed streams (second word of the SeedSequence), one per sensor
STREAM_GNSS = 9101
STREAM_GYRO = 9102
STREAM_VEL = 9103
STREAM_VEL_BIAS = 9104


class SensorError(ValueError):
    """A [sensors] table is malformed."""


def _num(x: Any, what: str, lo: float | None = None, hi: float | None = None, lo_open: bool = False) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise SensorError(f"sensors.{what}: expected a finite number, got {x!r}")
    v = float(x)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise SensorError(f"sensors.{what} = {v!r}: must be {'>' if lo_open else '>='} {lo}")
    if hi is not None and v > hi:
        raise SensorError(f"sensors.{what} = {v!r}: must be <= {hi}")
    return v


@dataclass
class Jump:
    """A scheduled GNSS position error: fixes sampled in [t_s, t_s + duration_s) are offset by offset_m."""

    t_s: float
    duration_s: float = 0.0
    offset_m: tuple[float, float] = (50.0, 0.0)


@dataclass
class GnssCfg:
    rate_hz: float = 1.0          # fixes per second, (0, control rate]; 1 / rate_hz a whole number of periods
    latency_s: float = 0.2        # sample-to-delivery delay, s, [0, 10]
    noise_m: float = 0.2          # white noise std per axis, m
    bias_sigma_m: float = 0.3     # Gauss-Markov bias stationary std per axis, m
    bias_tau_s: float = 300.0     # its correlation time, s, > 0
    dropouts: list[tuple[float, float]] = field(default_factory=list)
    jumps: list[Jump] = field(default_factory=list)
    frozen: list[tuple[float, float]] = field(default_factory=list)
    invalid: list[tuple[float, float]] = field(default_factory=list)


@dataclass
class GyroCfg:
    rate_hz: float = 10.0
    latency_s: float = 0.0
    noise_deg: float = 0.05
    bias_sigma_deg: float = 0.0
    bias_tau_s: float = 600.0
    frozen: list[tuple[float, float]] = field(default_factory=list)
    invalid: list[tuple[float, float]] = field(default_factory=list)


@dataclass
class VelCfg:
    enabled: bool = False
    rate_hz: float = 1.0
    latency_s: float = 0.0
    noise_m_s: float = 0.02
    noise_deg_s: float = 0.01
    bias_sigma_m_s: float = 0.0
    bias_tau_s: float = 600.0
    dropouts: list[tuple[float, float]] = field(default_factory=list)


@dataclass
class SensorsCfg:
    """A scenario's [sensors] table. ``ideal = true`` (the default, the paper): the controller gets the true LF
    state of eq. (1), no noise, no delay, no wave motion."""

    ideal: bool = True
    gnss: GnssCfg = field(default_factory=GnssCfg)
    gyro: GyroCfg = field(default_factory=GyroCfg)
    vel: VelCfg = field(default_factory=VelCfg)


_GNSS_KEYS = {"rate_hz", "latency_s", "noise_m", "bias_sigma_m", "bias_tau_s", "dropouts", "jumps", "frozen",
              "invalid"}
_GYRO_KEYS = {"rate_hz", "latency_s", "noise_deg", "bias_sigma_deg", "bias_tau_s", "frozen", "invalid"}
_VEL_KEYS = {"enabled", "rate_hz", "latency_s", "noise_m_s", "noise_deg_s", "bias_sigma_m_s", "bias_tau_s",
             "dropouts"}


def _sub(spec: Mapping[str, Any], key: str, known: set[str]) -> dict[str, Any]:
    t = spec.get(key, {})
    if not isinstance(t, dict):
        raise SensorError(f"[sensors.{key}]: expected a table, got {t!r}")
    unknown = set(t) - known
    if unknown:
        raise SensorError(f"[sensors.{key}]: unknown keys {sorted(unknown)} (known: {', '.join(sorted(known))})")
    return t


def _rate_latency(t: Mapping[str, Any], pre: str, d: Any) -> tuple[float, float]:
    return (_num(t.get("rate_hz", d.rate_hz), f"{pre}.rate_hz", 0.0, 1000.0, lo_open=True),
            _num(t.get("latency_s", d.latency_s), f"{pre}.latency_s", 0.0, 10.0))


def _windows(t: Mapping[str, Any], what: str) -> list[tuple[float, float]]:
    """A list of [t0, t1] windows (s, t1 > t0) from t[key], key the last part of what."""
    raw = t.get(what.rsplit(".", 1)[-1], [])
    if not isinstance(raw, list):
        raise SensorError(f"sensors.{what}: expected a list of [t0, t1], got {raw!r}")
    out = []
    for w in raw:
        if not isinstance(w, list) or len(w) != 2:
            raise SensorError(f"sensors.{what}: expected [t0, t1] pairs, got {w!r}")
        t0 = _num(w[0], f"{what} t0")
        t1 = _num(w[1], f"{what} t1")
        if not t1 > t0:
            raise SensorError(f"sensors.{what}: window {w!r} needs t1 > t0")
        out.append((t0, t1))
    return out


def sensors_from(spec: Mapping[str, Any] | None) -> SensorsCfg:
    """Validate a scenario's [sensors] table (absent: ideal sensors). Every malformed value is a SensorError."""
    spec = spec or {}
    if not isinstance(spec, Mapping):
        raise SensorError(f"[sensors]: expected a table, got {spec!r}")
    unknown = set(spec) - {"ideal", "gnss", "gyro", "vel"}
    if unknown:
        raise SensorError(f"[sensors]: unknown keys {sorted(unknown)} (known: gnss, gyro, ideal, vel)")
    ideal = spec.get("ideal", True)
    if not isinstance(ideal, bool):
        raise SensorError(f"sensors.ideal = {ideal!r}: expected true or false")
    g = _sub(spec, "gnss", _GNSS_KEYS)
    dg = GnssCfg()
    rate, lat = _rate_latency(g, "gnss", dg)
    drops = _windows(g, "gnss.dropouts")
    jumps_raw = g.get("jumps", [])
    if not isinstance(jumps_raw, list) or not all(isinstance(j, dict) for j in jumps_raw):
        raise SensorError(f"sensors.gnss.jumps: expected a list of tables, got {jumps_raw!r}")
    jumps = []
    for j in jumps_raw:
        bad = set(j) - {"t_s", "duration_s", "offset_m"}
        if bad or "t_s" not in j:
            raise SensorError(f"sensors.gnss.jumps: each needs t_s (and duration_s, offset_m); got {j!r}")
        off = j.get("offset_m", [50.0, 0.0])
        if not isinstance(off, list) or len(off) != 2:
            raise SensorError(f"sensors.gnss.jumps.offset_m: expected [dN m, dE m], got {off!r}")
        jumps.append(Jump(t_s=_num(j["t_s"], "gnss.jumps.t_s"),
                          duration_s=_num(j.get("duration_s", 0.0), "gnss.jumps.duration_s", 0.0),
                          offset_m=(_num(off[0], "gnss.jumps.offset_m"), _num(off[1], "gnss.jumps.offset_m"))))
    gnss = GnssCfg(rate_hz=rate, latency_s=lat,
                   noise_m=_num(g.get("noise_m", dg.noise_m), "gnss.noise_m", 0.0, 100.0),
                   bias_sigma_m=_num(g.get("bias_sigma_m", dg.bias_sigma_m), "gnss.bias_sigma_m", 0.0, 100.0),
                   bias_tau_s=_num(g.get("bias_tau_s", dg.bias_tau_s), "gnss.bias_tau_s", 0.0, 1e6, lo_open=True),
                   dropouts=drops, jumps=jumps, frozen=_windows(g, "gnss.frozen"),
                   invalid=_windows(g, "gnss.invalid"))
    y = _sub(spec, "gyro", _GYRO_KEYS)
    dy = GyroCfg()
    rate, lat = _rate_latency(y, "gyro", dy)
    gyro = GyroCfg(rate_hz=rate, latency_s=lat,
                   noise_deg=_num(y.get("noise_deg", dy.noise_deg), "gyro.noise_deg", 0.0, 90.0),
                   bias_sigma_deg=_num(y.get("bias_sigma_deg", dy.bias_sigma_deg), "gyro.bias_sigma_deg", 0.0, 90.0),
                   bias_tau_s=_num(y.get("bias_tau_s", dy.bias_tau_s), "gyro.bias_tau_s", 0.0, 1e6, lo_open=True),
                   frozen=_windows(y, "gyro.frozen"), invalid=_windows(y, "gyro.invalid"))
    v = _sub(spec, "vel", _VEL_KEYS)
    dv = VelCfg()
    en = v.get("enabled", dv.enabled)
    if not isinstance(en, bool):
        raise SensorError(f"sensors.vel.enabled = {en!r}: expected true or false")
    rate, lat = _rate_latency(v, "vel", dv)
    vel = VelCfg(enabled=en, rate_hz=rate, latency_s=lat,
                 noise_m_s=_num(v.get("noise_m_s", dv.noise_m_s), "vel.noise_m_s", 0.0, 10.0),
                 noise_deg_s=_num(v.get("noise_deg_s", dv.noise_deg_s), "vel.noise_deg_s", 0.0, 90.0),
                 bias_sigma_m_s=_num(v.get("bias_sigma_m_s", dv.bias_sigma_m_s), "vel.bias_sigma_m_s", 0.0, 10.0),
                 bias_tau_s=_num(v.get("bias_tau_s", dv.bias_tau_s), "vel.bias_tau_s", 0.0, 1e6, lo_open=True),
                 dropouts=_windows(v, "vel.dropouts"))
    return SensorsCfg(ideal=ideal, gnss=gnss, gyro=gyro, vel=vel)


def gauss_markov(rng: np.random.Generator, n: int, dim: int, sigma: float, tau_s: float, Ts: float) -> np.ndarray:
    """n samples (n, dim) of a stationary first-order Gauss-Markov process, std sigma, correlation time tau_s,
    sampled every Ts: b_{m+1} = a b_m + sigma sqrt(1 - a^2) n_m, a = exp(-Ts / tau_s), b_0 ~ N(0, sigma^2)."""
    z = rng.standard_normal((n, dim))
    out = np.zeros((n, dim))
    if sigma <= 0.0 or n == 0:
        return out
    a = math.exp(-Ts / tau_s)
    q = sigma * math.sqrt(1.0 - a * a)
    out[0] = sigma * z[0]
    for m in range(1, n):
        out[m] = a * out[m - 1] + q * z[m]
    return out


class _Channel:
    """One sensor's sample grid, delivery queue and latest delivered sample."""

    def __init__(self, name: str, rate_hz: float, latency_s: float, dt: float, duration_s: float) -> None:
        per = 1.0 / (rate_hz * dt)
        if abs(per - round(per)) > 1e-6 or round(per) < 1:
            raise SensorError(f"sensors.{name}.rate_hz = {rate_hz:g}: 1 / rate must be a whole number of control "
                              f"periods ({dt:g} s)")
        self.name = name
        self.every = int(round(per))               # control steps per sample
        self.Ts = self.every * dt
        self.lag = int(math.ceil(latency_s / dt - 1e-9))  # delivery delay in control steps
        # sample indices m: t_s = m Ts, from before t = 0 (priming) to the end
        self.m0 = -int(math.ceil((self.lag * dt + self.Ts) / self.Ts))
        self.m1 = int(math.floor(duration_s / self.Ts + 1e-9))
        self.n = self.m1 - self.m0 + 1
        self.queue: deque[tuple[int, float, Any]] = deque()   # (deliver step, t_sample, value)
        self.latest: Any = None
        self.latest_t: float = math.nan
        self.prev: Any = None
        self.prev_t: float = math.nan
        self.n_samples = 0
        self.n_delivered = 0
        self.n_dropped = 0
        self.n_frozen = 0
        self.n_invalid = 0
        self.last_pushed: Any = None

    def index(self, m: int) -> int:
        return m - self.m0

    def push(self, k_sample: int, t_s: float, value: Any, frozen: bool = False, invalid: bool = False) -> None:
        """Queue a sample; invalid: every component NaN; frozen: the last queued value again (if any)."""
        if invalid:
            value = tuple(math.nan for _ in value) if isinstance(value, tuple) else math.nan
            self.n_invalid += 1
        elif frozen and self.last_pushed is not None:
            value = self.last_pushed
            self.n_frozen += 1
        self.queue.append((k_sample + self.lag, t_s, value))
        self.last_pushed = value
        self.n_samples += 1

    def deliver(self, k: int) -> bool:
        fresh = False
        while self.queue and self.queue[0][0] <= k:
            _, ts, val = self.queue.popleft()
            self.prev, self.prev_t = self.latest, self.latest_t
            self.latest, self.latest_t = val, ts
            self.n_delivered += 1
            fresh = True
        return fresh


#: truth(t) -> (eta_total [N m, E m, psi rad], nu_total body [u, v, r]) for t < 0 (priming)
TruthFn = Callable[[float], tuple[Sequence[float], Sequence[float]]]


@dataclass
class Reading:
    """What the sensors have delivered by one control step."""

    pos: tuple[float, float] | None      # latest GNSS fix, N m, E m
    psi: float | None                    # latest heading, rad in [-pi, pi)
    nu: tuple[float, float, float] | None  # latest velocity sample (None if the sensor is off)
    fresh_pos: bool
    fresh_hdg: bool
    fresh_vel: bool
    pos_t: float = math.nan              # sample time of pos, s
    psi_t: float = math.nan
    pos_prev: tuple[float, float] | None = None
    pos_prev_t: float = math.nan
    psi_prev: float | None = None
    psi_prev_t: float = math.nan


class Sensors:
    """The sensor suite of one run (realistic sensors). ``step(k, eta_tot, nu_tot)`` once per control step."""

    def __init__(self, cfg: SensorsCfg, dt: float, duration_s: float, seed: int) -> None:
        self.cfg = cfg
        self.dt = float(dt)
        self.gnss = _Channel("gnss", cfg.gnss.rate_hz, cfg.gnss.latency_s, dt, duration_s)
        self.gyro = _Channel("gyro", cfg.gyro.rate_hz, cfg.gyro.latency_s, dt, duration_s)
        self.vel = _Channel("vel", cfg.vel.rate_hz, cfg.vel.latency_s, dt, duration_s) if cfg.vel.enabled else None
        g, y = cfg.gnss, cfg.gyro
        rg = np.random.default_rng(np.random.SeedSequence([int(seed), STREAM_GNSS]))
        self._g_white = (g.noise_m * rg.standard_normal((self.gnss.n, 2))).tolist()
        self._g_bias = gauss_markov(rg, self.gnss.n, 2, g.bias_sigma_m, g.bias_tau_s, self.gnss.Ts).tolist()
        ry = np.random.default_rng(np.random.SeedSequence([int(seed), STREAM_GYRO]))
        d2r = math.pi / 180.0
        self._y_white = (y.noise_deg * d2r * ry.standard_normal(self.gyro.n)).tolist()
        self._y_bias = gauss_markov(ry, self.gyro.n, 1, y.bias_sigma_deg * d2r, y.bias_tau_s,
                                    self.gyro.Ts)[:, 0].tolist()
        if self.vel is not None:
            rv = np.random.default_rng(np.random.SeedSequence([int(seed), STREAM_VEL]))
            sd = np.array([cfg.vel.noise_m_s, cfg.vel.noise_m_s, cfg.vel.noise_deg_s * d2r])
            self._v_white = (sd * rv.standard_normal((self.vel.n, 3))).tolist()
            rb = np.random.default_rng(np.random.SeedSequence([int(seed), STREAM_VEL_BIAS]))
            self._v_bias = gauss_markov(rb, self.vel.n, 2, cfg.vel.bias_sigma_m_s, cfg.vel.bias_tau_s,
                                        self.vel.Ts).tolist()
        # jump: the sample indices each offset applies to
        self._jump_off: dict[int, tuple[float, float]] = {}
        for j in g.jumps:
            m_a = int(math.ceil(j.t_s / self.gnss.Ts - 1e-9))
            m_b = m_a + 1 if j.duration_s <= 0.0 else int(math.ceil((j.t_s + j.duration_s) / self.gnss.Ts - 1e-9))
            for m in range(m_a, max(m_b, m_a + 1)):
                o = self._jump_off.get(m, (0.0, 0.0))
                self._jump_off[m] = (o[0] + j.offset_m[0], o[1] + j.offset_m[1])
        self.n_jumped = 0

    # -------------------------------------------------------------------------------------------------------
    @staticmethod
    def _inside(t_s: float, windows: list[tuple[float, float]]) -> bool:
        return any(t0 <= t_s < t1 for t0, t1 in windows)

    def _sample(self, ch: _Channel, m: int, k_sample: int, t_s: float, eta: Sequence[float],
                nu: Sequence[float]) -> None:
        i = ch.index(m)
        if ch is self.gnss:
            g = self.cfg.gnss
            if self._inside(t_s, g.dropouts):
                ch.n_dropped += 1
                return
            w, b = self._g_white[i], self._g_bias[i]
            jn, je = self._jump_off.get(m, (0.0, 0.0))
            if jn or je:
                self.n_jumped += 1
            ch.push(k_sample, t_s, (eta[0] + b[0] + w[0] + jn, eta[1] + b[1] + w[1] + je),
                    frozen=self._inside(t_s, g.frozen), invalid=self._inside(t_s, g.invalid))
        elif ch is self.gyro:
            y = self.cfg.gyro
            ch.push(k_sample, t_s, wrap_pi(eta[2] + self._y_bias[i] + self._y_white[i]),
                    frozen=self._inside(t_s, y.frozen), invalid=self._inside(t_s, y.invalid))
        else:
            if self._inside(t_s, self.cfg.vel.dropouts):
                ch.n_dropped += 1
                return
            w3, bv = self._v_white[i], self._v_bias[i]
            ch.push(k_sample, t_s, (nu[0] + bv[0] + w3[0], nu[1] + bv[1] + w3[1], nu[2] + w3[2]))

    def _channels(self) -> list[_Channel]:
        return [c for c in (self.gnss, self.gyro, self.vel) if c is not None]

    def prime(self, truth: TruthFn) -> None:
        """Samples taken before t = 0 (the ship waiting for DP): truth(t_s) for every t_s < 0 of each grid."""
        for ch in self._channels():
            for m in range(ch.m0, 0):
                t_s = m * ch.Ts
                eta, nu = truth(t_s)
                self._sample(ch, m, m * ch.every, t_s, eta, nu)

    def step(self, k: int, eta: Sequence[float], nu: Sequence[float]) -> Reading:
        """Control step k (t = k dt) with the total (LF + WF) pose eta (earth) and velocity nu (body): take the
        samples due now, deliver what has arrived, return the latest readings and which are fresh."""
        t = k * self.dt
        for ch in self._channels():
            if k % ch.every == 0:
                m = k // ch.every
                if m <= ch.m1:
                    self._sample(ch, m, k, t, eta, nu)
        fp = self.gnss.deliver(k)
        fh = self.gyro.deliver(k)
        fv = self.vel.deliver(k) if self.vel is not None else False
        g, y = self.gnss, self.gyro
        return Reading(pos=g.latest, psi=y.latest, nu=self.vel.latest if self.vel is not None else None,
                       fresh_pos=fp, fresh_hdg=fh, fresh_vel=fv, pos_t=g.latest_t, psi_t=y.latest_t,
                       pos_prev=g.prev, pos_prev_t=g.prev_t, psi_prev=y.prev, psi_prev_t=y.prev_t)

    def counters(self) -> dict[str, int]:
        out = {"gnss_samples": self.gnss.n_samples, "gnss_delivered": self.gnss.n_delivered,
               "gnss_dropped": self.gnss.n_dropped, "gnss_jumped": self.n_jumped,
               "gnss_frozen": self.gnss.n_frozen, "gnss_invalid": self.gnss.n_invalid,
               "gyro_samples": self.gyro.n_samples, "gyro_delivered": self.gyro.n_delivered,
               "gyro_frozen": self.gyro.n_frozen, "gyro_invalid": self.gyro.n_invalid}
        if self.vel is not None:
            out.update(vel_samples=self.vel.n_samples, vel_delivered=self.vel.n_delivered,
                       vel_dropped=self.vel.n_dropped)
        return out


class RawFeed:
    """MEASURED-mode input from realistic sensors ("raw-fed", D-SEA-3): the law gets the latest measurement.

    eta_in = [latest fix N, E; latest heading], held between samples (zero-order hold).
    nu_in  = the velocity sensor's latest sample if it is on; otherwise the backward difference of the two latest
             fixes and headings over their sample times, position rotated into body axes by the latest heading at
             the step the fix arrives:
                 [u, v] = R(psi)^T (p_m - p_{m-1}) / (t_m - t_{m-1}),   r = wrap(psi_m - psi_{m-1}) / (t_m - t_{m-1})
             held between samples; 0 until two samples have arrived; a difference with an invalid (NaN) sample
             keeps the held value (the NaN reaches the law through eta only). Unfiltered on purpose: it is what the
             law gets when nothing stands between it and the sensors.
    """

    def __init__(self) -> None:
        self.u = 0.0
        self.v = 0.0
        self.r = 0.0

    def __call__(self, rd: Reading) -> tuple[list[float], list[float]]:
        if rd.pos is None or rd.psi is None:
            raise RuntimeError("raw feed: no GNSS fix or heading delivered at engage (priming failed)")
        psi = rd.psi
        if rd.nu is not None:
            nu = [rd.nu[0], rd.nu[1], rd.nu[2]]
        else:
            if rd.fresh_pos and rd.pos_prev is not None and rd.pos_t > rd.pos_prev_t:
                dtp = rd.pos_t - rd.pos_prev_t
                dn = (rd.pos[0] - rd.pos_prev[0]) / dtp
                de = (rd.pos[1] - rd.pos_prev[1]) / dtp
                c, s = math.cos(psi), math.sin(psi)
                u, v = c * dn + s * de, -s * dn + c * de
                if math.isfinite(u) and math.isfinite(v):
                    self.u, self.v = u, v
            if rd.fresh_hdg and rd.psi_prev is not None and rd.psi_t > rd.psi_prev_t:
                r = wrap_pi(psi - rd.psi_prev) / (rd.psi_t - rd.psi_prev_t)
                if math.isfinite(r):
                    self.r = r
            nu = [self.u, self.v, self.r]
        return [rd.pos[0], rd.pos[1], psi], nu
