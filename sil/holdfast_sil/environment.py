"""Environmental loads of eq. (45) for the paper's Table 2 sea states: wind with gusts, current, wave drift.

    tau_wind = 0.5 C_w(theta_w) rho_a V_w(t)^2 L^2              (eq. 45; L^3 for the yaw moment, D-SIL-1)
    tau_cu   = 0.5 C_c(theta_c) rho_w V_c^2 L^2                  (eq. 45; L^3 for the yaw moment)
    tau_wave = 2 int_0^inf S(omega) C_wa(theta_wa, omega) d omega (eq. 45, the mean) + slowly varying part

* Waves: the ITTC two-parameter spectrum in H_1/3 and the mean period T_1 = T01 = 2 pi m0/m1 (ITTC 1978)
      S(omega) = 173 H^2 / (T1^4 omega^5) exp(-691 / (T1^4 omega^4))      [m^2 s], m0 = H^2/16
  sampled by N components of random frequency within equal bins (no repetition period) and random phase.
  Slowly varying drift by Newman's approximation, keeping the difference-frequency terms only:
      F_i(t) = g_i(gamma) | sum_j A_j sqrt(T0_i(omega_j)) exp(i (omega_j t + eps_j)) |^2,  A_j^2 = 2 S(omega_j) d omega
  whose mean is sum_j A_j^2 T_i(omega_j) = 2 int S T_i d omega, the paper's eq. (45) (D-SIL-3).
* Wind: mean speed V10 plus gusts from the Davenport spectrum (Davenport 1961; Fossen 2011 section 8.1)
      f S(f) / (kappa V10^2) = 4 x^2 / (1 + x^2)^(4/3),   x = 1200 f / V10,   kappa = 0.0026 (open sea)
  whose variance is 6 kappa V10^2; harmonic superposition, fixed mean direction (D-SIL-4).
* Current: constant speed and direction (Table 2 gives one speed).

Every time series is a finite sum of bounded harmonics (bounded by construction) drawn from one seeded
numpy Generator, and is precomputed on the RK4 stage grid (half the physics step) before a run: the hot loop
only indexes lists and interpolates the direction tables (1 deg grid). Directions are not in the paper;
holdfast's choices are in data/sea_states.toml (D-SIL-5).
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import coeffs

try:  # the precomputation's trigonometry in C (sil/csrc/hf_plant.c): the same bits, about 1.5 times faster
    from . import _hf_plant as _cplant  # type: ignore[attr-defined]
except ImportError:  # not built: numpy does it
    _cplant = None

KNOT = 1852.0 / 3600.0  # m/s


#: SeaState.trig values
TRIG_MODES = ("exact", "table")


@dataclass
class SeaState:
    """One sea state: Table 2 values plus holdfast's directions (the direction each comes FROM, earth frame,
    deg clockwise from north) and spectral discretisation."""

    Hs_m: float = 0.0
    T01_s: float = 6.0
    wind_kn: float = 0.0
    current_kn: float = 0.0
    wind_from_deg: float = 55.0
    wave_from_deg: float = 10.0
    current_from_deg: float = 10.0
    gusts: bool = True
    kappa: float = 0.0026
    n_wave: int = 120
    n_wind: int = 80
    omega_min: float = 0.2
    omega_max: float = 3.0
    f_wind_min_hz: float = 5.0e-4
    f_wind_max_hz: float = 0.5
    #: growing weather (holdfast, for the consequence analysis; docs/capability.md): the intensity w(t) goes
    #: linearly from ramp_from at ramp_t0_s to ramp_to at ramp_t1_s (constant outside); wind speed, current speed
    #: and wave height scale with w, so every load scales with w^2 (the gust and wave spectra keep their shape).
    #: ramp_from = ramp_to = 1: no ramp (the paper's scenarios).
    ramp_t0_s: float = 0.0
    ramp_t1_s: float = 0.0
    ramp_from: float = 1.0
    ramp_to: float = 1.0
    #: how the precomputation forms its phases (docs/capability.md "Fast phases"): "exact" (the default, every
    #: scenario's regression anchor) takes sin and cos of every phase omega_j t + eps_j on the grid; "table" forms
    #: e^{i omega_j t} by angle addition from a table of one chunk's steps and one exact phasor per chunk
    #: (bounded error of a few ulp, no drift; results equal to exact within the documented tolerance only)
    trig: str = "exact"
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def ramped(self) -> bool:
        return not (self.ramp_from == 1.0 and self.ramp_to == 1.0)

    def intensity(self, t: np.ndarray) -> np.ndarray:
        """w(t) of the ramp (1 without one)."""
        if not self.ramped:
            return np.ones_like(np.asarray(t, dtype=float))
        span = max(self.ramp_t1_s - self.ramp_t0_s, 1e-9)
        x = np.clip((np.asarray(t, dtype=float) - self.ramp_t0_s) / span, 0.0, 1.0)
        return self.ramp_from + (self.ramp_to - self.ramp_from) * x

    def __post_init__(self) -> None:
        for name in ("Hs_m", "T01_s", "wind_kn", "current_kn", "wind_from_deg", "wave_from_deg", "current_from_deg",
                     "kappa", "omega_min", "omega_max", "f_wind_min_hz", "f_wind_max_hz", "ramp_t0_s", "ramp_t1_s",
                     "ramp_from", "ramp_to"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"sea.{name} = {v!r}: expected a finite number")
        for name in ("n_wave", "n_wind"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"sea.{name} = {v!r}: expected a whole number >= 1")
        if not isinstance(self.gusts, bool):
            raise ValueError(f"sea.gusts = {self.gusts!r}: expected true or false")
        if self.trig not in TRIG_MODES:
            raise ValueError(f"sea.trig = {self.trig!r}: expected one of {', '.join(TRIG_MODES)}")
        if min(self.Hs_m, self.wind_kn, self.current_kn, self.kappa) < 0.0:
            raise ValueError("sea.Hs_m, wind_kn, current_kn and kappa must be >= 0")
        if not (self.T01_s > 0.0 and 0.0 < self.omega_min < self.omega_max
                and 0.0 < self.f_wind_min_hz < self.f_wind_max_hz):
            raise ValueError("sea: T01_s > 0, 0 < omega_min < omega_max and 0 < f_wind_min_hz < f_wind_max_hz needed")
        if not (0.0 <= self.ramp_t0_s <= self.ramp_t1_s and self.ramp_from >= 0.0 and self.ramp_to >= 0.0):
            raise ValueError("sea: 0 <= ramp_t0_s <= ramp_t1_s and ramp_from, ramp_to >= 0 needed")

    @property
    def enabled(self) -> bool:
        return self.Hs_m > 0.0 or self.wind_kn > 0.0 or self.current_kn > 0.0


def load_sea_states() -> dict[str, dict[str, Any]]:
    """The shipped table (data/sea_states.toml): Table 2 cases with holdfast's directions."""
    with open(coeffs.DATA / "sea_states.toml", "rb") as fh:
        return tomllib.load(fh)


def sea_state_from(spec: Mapping[str, Any]) -> SeaState:
    """Build a SeaState from a scenario's [sea] table: ``case = "1"`` picks Table 2, other keys override."""
    base: dict[str, Any] = {}
    case = spec.get("case")
    if case is not None and str(case) != "none":
        table = load_sea_states()
        key = f"case{case}"
        if key not in table:
            raise ValueError(f"sea.case = {case!r}: not in data/sea_states.toml ({', '.join(table)})")
        base.update({k: v for k, v in table[key].items() if k != "description"})
    base.update({k: v for k, v in spec.items() if k != "case"})
    known = {f for f in SeaState.__dataclass_fields__ if f != "extra"}
    unknown = set(base) - known
    if unknown:
        raise ValueError(f"[sea]: unknown keys {sorted(unknown)}")
    return SeaState(**base)


def ittc_spectrum(omega: np.ndarray, Hs_m: float, T1_s: float) -> np.ndarray:
    """ITTC two-parameter wave spectrum S(omega), m^2 s, in H_1/3 and mean period T1 = 2 pi m0 / m1."""
    w = np.asarray(omega, dtype=float)
    out = np.zeros_like(w)
    pos = w > 0
    # S(omega) = 173 H^2 / (T1^4 omega^5) exp(-691 / (T1^4 omega^4))
    out[pos] = 173.0 * Hs_m ** 2 / (T1_s ** 4 * w[pos] ** 5) * np.exp(-691.0 / (T1_s ** 4 * w[pos] ** 4))
    return out


def davenport_spectrum(f_hz: np.ndarray, V10: float, kappa: float = 0.0026) -> np.ndarray:
    """Davenport gust spectrum S(f), (m/s)^2/Hz: f S / (kappa V10^2) = 4 x^2 / (1 + x^2)^(4/3), x = 1200 f/V10."""
    f = np.asarray(f_hz, dtype=float)
    if V10 <= 0:
        return np.zeros_like(f)
    x = 1200.0 * f / V10
    return 4.0 * kappa * V10 ** 2 * x ** 2 / ((1.0 + x ** 2) ** (4.0 / 3.0) * f)


def _lut_eval(lut: list[tuple[float, float, float]], gamma_deg: float) -> tuple[float, float, float]:
    g = gamma_deg - 360.0 * math.floor(gamma_deg / 360.0)
    i = int(g)
    fr = g - i
    a = lut[i]
    b = lut[i + 1]
    return (a[0] + fr * (b[0] - a[0]), a[1] + fr * (b[1] - a[1]), a[2] + fr * (b[2] - a[2]))


#: SeaState fields the precomputed series depend on (not the directions)
_SERIES_FIELDS = ("Hs_m", "T01_s", "wind_kn", "current_kn", "gusts", "kappa", "n_wave", "n_wind", "omega_min",
                  "omega_max", "f_wind_min_hz", "f_wind_max_hz", "trig")
_PRECOMPUTED: dict[Any, dict[str, Any]] = {}
_PRECOMPUTED_MAX = 0


def keep_precomputed(maxsize: int) -> None:
    """Keep the precomputed series of the last ``maxsize`` distinct sea states (0: off, the default) in this
    process, for analyses that run the same sea from many directions (the capability rose): a later Environment
    with the same magnitudes, spectra, duration, grid and seed reuses the very same arrays (so bit-identical
    results) and only takes its own directions."""
    global _PRECOMPUTED_MAX
    if isinstance(maxsize, bool) or not isinstance(maxsize, int) or maxsize < 0:
        raise ValueError(f"keep_precomputed({maxsize!r}): expected a whole number >= 0")
    _PRECOMPUTED_MAX = maxsize
    while len(_PRECOMPUTED) > maxsize:
        del _PRECOMPUTED[next(iter(_PRECOMPUTED))]


class _CTrig:
    """The precomputation's two trigonometric sums' terms in C (hf_env_phasors, hf_env_cos)."""

    def __init__(self, mod: Any) -> None:
        self.ffi, self.lib = mod.ffi, mod.lib

    def _p(self, a: np.ndarray) -> Any:
        return self.ffi.cast("double *", self.ffi.from_buffer(a))

    def phasors(self, t: np.ndarray, w: np.ndarray, eps: np.ndarray) -> np.ndarray:
        t, w, eps = (np.ascontiguousarray(a, dtype=np.float64) for a in (t, w, eps))
        ph = np.empty((t.size, w.size), dtype=complex)
        self.lib.hf_env_phasors(self._p(t), t.size, self._p(w), self._p(eps), w.size,
                                self.ffi.cast("double *", self.ffi.from_buffer(ph)))
        return ph

    def gusts(self, t: np.ndarray, w: np.ndarray, phi: np.ndarray, amp: np.ndarray) -> np.ndarray:
        t, w, phi, amp = (np.ascontiguousarray(a, dtype=np.float64) for a in (t, w, phi, amp))
        out = np.empty((t.size, w.size))
        self.lib.hf_env_cos(self._p(t), t.size, self._p(w), self._p(phi), w.size, self._p(amp), self._p(out))
        return out


def _c_trig() -> _CTrig | None:
    """The C trigonometry when built and not switched off (HOLDFAST_PLANT=python: numpy, the reference)."""
    if _cplant is None or os.environ.get("HOLDFAST_PLANT", "c") == "python":
        return None
    return _CTrig(_cplant)


class _TablePhases:
    """e^{i (w_j t_k + p_j)} on the grid t_k = k dt by angle addition (SeaState.trig = "table"): a chunk's rows
    are S[m, j] e^{i (w_j t_lo + p_j)}, S[m, j] = e^{i w_j m dt} tabulated once for m < chunk, so a sum
    sum_j S[m, j] base_j c_j is one matrix product S @ (base c) and the run takes chunk + n / chunk phasors per
    component instead of n. Each term carries the rounding of two phasors and one product (a few ulp, the same
    order as the exact path's own phase rounding, ulp(w t) ~ 2e-13 rad at 500 s), and nothing accumulates."""

    def __init__(self, dt: float, w: np.ndarray, p: np.ndarray, chunk: int) -> None:
        self.dt, self.w, self.p = float(dt), np.asarray(w, dtype=float), np.asarray(p, dtype=float)
        x = self.w * (np.arange(chunk) * self.dt)[:, None]
        self.S = np.empty(x.shape, dtype=complex)
        self.S.real = np.cos(x)
        self.S.imag = np.sin(x)

    def base(self, lo: int) -> np.ndarray:
        """e^{i (w_j t_lo + p_j)}, t_lo = lo dt as the grid forms it."""
        x = self.w * (lo * self.dt) + self.p
        return np.cos(x) + 1j * np.sin(x)


class Environment:
    """Seeded, precomputed environmental loads for one run.

    ``load(t, psi, u, v, r)`` returns (X, Y, N) in body axes for any t on the precomputed grid (multiples of
    ``dt_grid``); off-grid times take the nearest grid point.
    """

    def __init__(self, sea: SeaState, duration_s: float, dt_grid: float, seed: int,
                 geom: coeffs.ShipGeometry = coeffs.GEOM, data_dir: Path = coeffs.DATA) -> None:
        self.sea = sea
        self.geom = geom
        self.data_dir = Path(data_dir)  # the vessel's coefficient tables (vessels.py; the paper's: data/)
        self.dt_grid = float(dt_grid)
        self._inv_dt = 1.0 / self.dt_grid
        self.seed = int(seed)
        key = None
        if _PRECOMPUTED_MAX:
            # every precomputed series depends on these, none on the directions (used only by load())
            key = (tuple(getattr(sea, f) for f in _SERIES_FIELDS), float(duration_s), self.dt_grid, self.seed, geom,
                   str(self.data_dir))
            hit = _PRECOMPUTED.pop(key, None)
            if hit is not None:
                _PRECOMPUTED[key] = hit  # most recently used last
                self.__dict__.update(hit)
                self.sea = sea
                self._wf = sea.wind_from_deg
                self._cf = sea.current_from_deg
                self._af = sea.wave_from_deg
                self._setup_ramp()
                return
        rng = np.random.default_rng(self.seed)
        n = int(math.ceil(duration_s / dt_grid)) + 8
        self.t_grid = np.arange(n) * dt_grid
        L = geom.L_m
        self._wind_lut = coeffs.periodic_lookup(coeffs.read_table("wind_coeffs.csv", self.data_dir))
        self._cur_lut = coeffs.periodic_lookup(coeffs.read_table("current_coeffs.csv", self.data_dir))
        self._dir_lut = coeffs.periodic_lookup(coeffs.read_table("wave_drift_dir.csv", self.data_dir))
        # (a, b - a) per 1-deg interval for load(): the differences formed once here instead of at every call
        self._wind_ld, self._cur_ld, self._dir_ld = (
            [(a[0], a[1], a[2], b[0] - a[0], b[1] - a[1], b[2] - a[2]) for a, b in zip(lut, lut[1:], strict=False)]
            for lut in (self._wind_lut, self._cur_lut, self._dir_lut))
        drift = coeffs.read_table("wave_drift_freq.csv", self.data_dir)

        # ---- wind: V(t) = V10 + sum_k sqrt(2 S(f_k) df_k) cos(2 pi f_k t + phi_k) (Davenport)
        V10 = sea.wind_kn * KNOT
        self.V10 = V10
        edges = np.geomspace(sea.f_wind_min_hz, sea.f_wind_max_hz, sea.n_wind + 1)
        fk = edges[:-1] + rng.random(sea.n_wind) * np.diff(edges)
        phik = rng.uniform(0.0, 2.0 * np.pi, sea.n_wind)
        ak = np.sqrt(2.0 * davenport_spectrum(fk, V10, sea.kappa) * np.diff(edges)) if sea.gusts else np.zeros(
            sea.n_wind)
        self.wind_f_hz, self.wind_amp, self.wind_phase = fk, ak, phik
        V = np.full(n, V10)
        trig = _c_trig()
        table = sea.trig == "table"
        if V10 > 0 and sea.gusts:
            tg = _TablePhases(dt_grid, 2.0 * np.pi * fk, phik, 4096) if table else None
            for lo in range(0, n, 4096):
                tt = self.t_grid[lo:lo + 4096, None]
                if tg is not None:
                    # sum_k a_k cos(w_k t + phi_k) = Re(S @ (a base))
                    V[lo:lo + 4096] += (tg.S[:tt.shape[0]] @ (ak * tg.base(lo))).real
                elif trig is None:
                    V[lo:lo + 4096] += (ak * np.cos(2.0 * np.pi * fk * tt + phik)).sum(axis=1)
                else:
                    V[lo:lo + 4096] += trig.gusts(tt[:, 0], 2.0 * np.pi * fk, phik, ak).sum(axis=1)
        V = np.maximum(V, 0.0)
        self.V_wind = V
        # q_w(t) L^2 = 0.5 rho_a V^2 L^2 (eq. 45)
        self.q_wind = 0.5 * coeffs.RHO_AIR * V ** 2 * L ** 2
        self._qw = self.q_wind.tolist()

        # ---- current: q_c L^2 = 0.5 rho_w Vc^2 L^2 (eq. 45)
        Vc = sea.current_kn * KNOT
        self.Vc = Vc
        self._qc = 0.5 * coeffs.RHO_WATER * Vc ** 2 * L ** 2

        # ---- waves: ITTC spectrum, random frequencies in equal bins, Newman difference-frequency drift
        wedges = np.linspace(sea.omega_min, sea.omega_max, sea.n_wave + 1)
        dw = np.diff(wedges)
        wj = wedges[:-1] + rng.random(sea.n_wave) * dw
        epsj = rng.uniform(0.0, 2.0 * np.pi, sea.n_wave)
        # A_j^2 = 2 S(omega_j) d omega
        Aj = np.sqrt(2.0 * ittc_spectrum(wj, sea.Hs_m, sea.T01_s) * dw) if sea.Hs_m > 0 else np.zeros(sea.n_wave)
        self.wave_omega, self.wave_amp, self.wave_phase = wj, Aj, epsj
        T0 = np.column_stack([np.interp(wj, drift[:, 0], drift[:, c]) for c in (1, 2, 3)])  # N/m^2
        self.wave_T0 = T0
        E = np.zeros((n, 3))
        if sea.Hs_m > 0:
            cj = Aj[:, None] * np.sqrt(T0)  # (n_wave, 3)
            tw = _TablePhases(dt_grid, wj, epsj, 2048) if table else None
            for lo in range(0, n, 2048):
                tt = self.t_grid[lo:lo + 2048, None]
                if tw is not None:
                    E[lo:lo + 2048] = np.abs(tw.S[:tt.shape[0]] @ (tw.base(lo)[:, None] * cj)) ** 2
                    continue
                # e^{i x}, x = omega_j t + eps_j, as cos x + i sin x: the same values as np.exp(1j * x)
                # (exp(0) = 1 exactly), without the scalar complex-exp loop (tests/python/test_capability.py
                # checks the identity)
                if trig is None:
                    x = wj * tt + epsj
                    ph = np.empty(x.shape, dtype=complex)  # (chunk, n_wave)
                    ph.real = np.cos(x)
                    ph.imag = np.sin(x)
                else:
                    ph = trig.phasors(tt[:, 0], wj, epsj)
                z = ph @ cj                          # (chunk, 3)
                # F_i(t) / g_i = | sum_j A_j sqrt(T0_i(omega_j)) e^{i(omega_j t + eps_j)} |^2 (Newman, diff. freq.)
                E[lo:lo + 2048] = np.abs(z) ** 2
        self.E_wave = E
        self._Ex = E[:, 0].tolist()
        self._Ey = E[:, 1].tolist()
        self._En = E[:, 2].tolist()
        self._n = n
        self._wf = sea.wind_from_deg
        self._cf = sea.current_from_deg
        self._af = sea.wave_from_deg
        self._L = L
        if key is not None:
            _PRECOMPUTED[key] = {k: v for k, v in self.__dict__.items() if k not in ("sea", "_wf", "_cf", "_af")}
            while len(_PRECOMPUTED) > _PRECOMPUTED_MAX:
                del _PRECOMPUTED[next(iter(_PRECOMPUTED))]
        self._setup_ramp()

    def _setup_ramp(self) -> None:
        """Growing weather: load() scaled by w(t)^2 on the grid (only when the sea has a ramp; the paper's runs
        keep the unscaled method, so their loads are the very same numbers)."""
        if not self.sea.ramped:
            return
        g2 = self.sea.intensity(np.arange(self._n) * self.dt_grid) ** 2
        self._ramp_g2 = g2.tolist()
        base = Environment.load.__get__(self)

        def load_ramped(t: float, psi: float, u: float = 0.0, v: float = 0.0, r: float = 0.0) -> tuple[
                float, float, float]:
            g = self._ramp_g2[int(t * self._inv_dt + 0.5)]
            x, y, n = base(t, psi, u, v, r)
            return (g * x, g * y, g * n)

        self.load = load_ramped  # type: ignore[method-assign]

    # ---------------------------------------------------------------------------------------------------------
    def mean_wave_drift(self) -> np.ndarray:
        """sum_j A_j^2 T0_i(omega_j): the mean of E_i(t), i.e. 2 int S(omega) T0_i(omega) d omega (discrete)."""
        return (self.wave_amp[:, None] ** 2 * self.wave_T0).sum(axis=0)

    def bounds(self) -> np.ndarray:
        """A priori bound on |X|, |Y|, |N| over all t and headings (finite sums of bounded harmonics)."""
        vmax = self.V10 + float(np.abs(self.wind_amp).sum())
        L = self._L
        w = np.abs(np.array(self._wind_lut)).max(axis=0) * 0.5 * coeffs.RHO_AIR * vmax ** 2 * L ** 2
        c = np.abs(np.array(self._cur_lut)).max(axis=0) * self._qc
        emax = (self.wave_amp[:, None] * np.sqrt(self.wave_T0)).sum(axis=0) ** 2
        a = np.abs(np.array(self._dir_lut)).max(axis=0) * emax
        out = w + c + a
        out[2] = w[2] * L + c[2] * L + a[2]
        return out

    def load(self, t: float, psi: float, u: float = 0.0, v: float = 0.0, r: float = 0.0) -> tuple[float, float,
                                                                                                     float]:
        """Total d = tau_wind + tau_wave + tau_cu (eq. 2) in body axes at time t and heading psi (rad).

        The run loop's hot path (four calls per physics step): plain list lookups; a time past the grid raises
        IndexError."""
        k = int(t * self._inv_dt + 0.5)
        psi_deg = psi * 57.29577951308232
        # _lut_eval of the three direction tables, written out (four calls per physics step; same operations:
        # for 0 < g < 360, g - 360 floor(g / 360) = g exactly, so the wrap is skipped there)
        g = self._wf - psi_deg
        if not 0.0 < g < 360.0:
            g = g - 360.0 * math.floor(g / 360.0)
        i = int(g)
        fr = g - i
        a = self._wind_ld[i]
        qw = self._qw[k]
        wx = qw * (a[0] + fr * a[3])
        wy = qw * (a[1] + fr * a[4])
        wn = qw * (a[2] + fr * a[5])
        if self._cf != self._wf:
            g = self._cf - psi_deg
            if not 0.0 < g < 360.0:
                g = g - 360.0 * math.floor(g / 360.0)
            i = int(g)
            fr = g - i
        a = self._cur_ld[i]
        qc = self._qc
        cx = qc * (a[0] + fr * a[3])
        cy = qc * (a[1] + fr * a[4])
        cn = qc * (a[2] + fr * a[5])
        if self._af != self._cf:  # the same direction gives the same (i, fr): computed once
            g = self._af - psi_deg
            if not 0.0 < g < 360.0:
                g = g - 360.0 * math.floor(g / 360.0)
            i = int(g)
            fr = g - i
        a = self._dir_ld[i]
        return (wx + cx + (a[0] + fr * a[3]) * self._Ex[k],
                wy + cy + (a[1] + fr * a[4]) * self._Ey[k],
                (wn + cn) * self._L + (a[2] + fr * a[5]) * self._En[k])


class NoEnvironment:
    """d = 0 (the paper's section 4.1 runs without environmental action)."""

    def load(self, t: float, psi: float, u: float = 0.0, v: float = 0.0, r: float = 0.0) -> tuple[float, float,
                                                                                                     float]:
        return 0.0, 0.0, 0.0

