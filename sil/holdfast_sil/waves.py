"""First-order (wave-frequency) hull motion in surge, sway and yaw: what the sensors see on top of eq. (1).

The paper's hull model (eq. 1) is the low-frequency (LF) one: it has no first-order wave motion, and holdfast's
hull keeps it that way (the LF dynamics never see this module). A ship at sea also oscillates at the wave
frequencies, and its GNSS and gyrocompass measure that motion too. This module computes it as the linear
response to the SAME sea the environment draws for the drift forces: the components omega_j, A_j, eps_j of
``Environment`` (ITTC spectrum in Hs and T1, waves from ``wave_from_deg``), so the wave groups that push the hull
slowly (Newman drift, D-SIL-3) and the oscillation on top of it are one sea (D-SEA-1).

    zeta(t)        = sum_j A_j cos(omega_j t + eps_j)                       wave elevation at the origin, m
    eta_wf,i(t)    = Re sum_j A_j H_i(omega_j, beta) exp(i (omega_j t + eps_j))      i = surge, sway (m), yaw (rad)
    nu_wf,i(t)     = Re sum_j A_j i omega_j H_i(omega_j, beta) exp(i (omega_j t + eps_j))
    beta           = wave_from_deg - psi_LF   (relative direction the waves come from, 0 = head seas)

Surge and sway are along the body axes of the LF heading; the earth-frame displacement is
R(psi_LF) [x_wf, y_wf] (the WF yaw is small; D-SEA-1).

H_i is a STAND-IN transfer function (RAO), shipped as ``data/wave_rao.csv`` and built by ``rao_model``: the rigid
body fit of the undisturbed water particle motion over the waterplane (L x B) and the draft T (Froude-Krylov, long
wave approximation, no diffraction or radiation damping; horizontal modes have no restoring force, so no
resonance). For a regular wave of unit amplitude from relative direction beta, wave number k = omega^2 / g:

    D(k)  = (1 - exp(-k T)) / (k T)                                  mean of exp(k z) over the draft
    u = k cos(beta) L / 2,   v = k sin(beta) B / 2
    H_x   = i cos(beta) D j0(u) j0(v)                                 m/m
    H_y   = i sin(beta) D j0(u) j0(v)                                 m/m
    H_n   = -D [sin(beta) (L/2) j1(u) j0(v) - cos(beta) (B/2) j0(u) j1(v)] 12 / (L^2 + B^2)     rad/m
    j0(u) = sin(u)/u,   j1(u) = sin(u)/u^2 - cos(u)/u   (spherical Bessel functions)

The particle displacement of a wave from beta is i (cos beta, sin beta) times the elevation phasor, so H_x and H_y
lead the elevation at the origin by 90 deg; H_n is the least-squares rotation of that displacement field over the
waterplane, whose long-wave limit is -k sin(beta) cos(beta) (L^2 - B^2) / (L^2 + B^2) (the hull turns with the
water, less the part of the field's shear its breadth resists). A user with a
seakeeping code's RAOs replaces the table (same columns). ``scale`` multiplies each DOF (default 1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import coeffs

RAO_FILE = "wave_rao.csv"
RAO_HEADER = (
    "First-order wave-frequency motion per unit wave amplitude (RAO), STAND-IN (docs/deviations.md D-SEA-1).\n"
    "Rigid-body fit of the undisturbed particle motion over L x B x T (L = 57.6 m, B = 22 m, T = 2.3 m); waves.py.\n"
    "beta = relative direction the waves come from, deg, 0 = head seas, 90 = from starboard beam (0..180; port\n"
    "side by symmetry). H = re + i im against the elevation at the origin: surge, sway m/m, yaw rad/m.\n"
    "omega_rad_s,beta_deg,Hx_re,Hx_im,Hy_re,Hy_im,Hn_re,Hn_im")

#: spectral peak of the ITTC spectrum: omega_p T1 = (4 * 691 / 5)^(1/4)
OMEGA_P_T1 = (4.0 * 691.0 / 5.0) ** 0.25


def peak_period_s(T01_s: float) -> float:
    """Tp of the ITTC two-parameter spectrum in T1: dS/domega = 0 at omega_p = (4 691 / 5)^(1/4) / T1, Tp = 1.296 T1."""
    return 2.0 * math.pi * T01_s / OMEGA_P_T1


def _j0(u: np.ndarray) -> np.ndarray:
    out = np.ones_like(u)
    nz = np.abs(u) > 1e-6
    out[nz] = np.sin(u[nz]) / u[nz]
    return out


def _j1(u: np.ndarray) -> np.ndarray:
    out = u / 3.0  # series: u/3 - u^3/30
    nz = np.abs(u) > 1e-3
    out[nz] = np.sin(u[nz]) / u[nz] ** 2 - np.cos(u[nz]) / u[nz]
    return out


def rao_model(omega: np.ndarray, beta_deg: np.ndarray,
              geom: coeffs.ShipGeometry = coeffs.GEOM) -> np.ndarray:
    """Complex H (len(omega), len(beta), 3) of the stand-in model (module docstring): surge, sway m/m, yaw rad/m."""
    w = np.asarray(omega, dtype=float)[:, None]
    b = np.radians(np.asarray(beta_deg, dtype=float))[None, :]
    L, B, T = geom.L_m, geom.B_m, geom.T_m
    k = w ** 2 / coeffs.G
    kT = k * T
    # D(k) = (1 - exp(-k T)) / (k T)
    D = np.where(kT > 1e-9, -np.expm1(-kT) / np.maximum(kT, 1e-300), 1.0)
    cb, sb = np.cos(b), np.sin(b)
    u = k * cb * L / 2.0
    v = k * sb * B / 2.0
    j0u, j0v, j1u, j1v = _j0(u), _j0(v), _j1(u), _j1(v)
    hx = 1j * cb * D * j0u * j0v
    hy = 1j * sb * D * j0u * j0v
    hn = -D * (sb * (L / 2.0) * j1u * j0v - cb * (B / 2.0) * j0u * j1v) * 12.0 / (L ** 2 + B ** 2)
    return np.stack([hx, hy, hn + 0j], axis=-1)


def rao_table(geom: coeffs.ShipGeometry = coeffs.GEOM) -> np.ndarray:
    """Rows (omega, beta_deg, Hx_re, Hx_im, Hy_re, Hy_im, Hn_re, Hn_im) on omega 0.1..3.0 step 0.05, beta 0..180
    step 5 (the shipped data/wave_rao.csv)."""
    w = np.round(np.arange(0.1, 3.0001, 0.05), 6)
    b = np.arange(0.0, 180.0001, 5.0)
    H = rao_model(w, b, geom)
    ww, bb = np.meshgrid(w, b, indexing="ij")
    cols = [ww.ravel(), bb.ravel()]
    for i in range(3):
        cols += [H[:, :, i].real.ravel(), H[:, :, i].imag.ravel()]
    return np.column_stack(cols)


def write_rao(directory: Path = coeffs.DATA) -> Path:
    """Regenerate data/wave_rao.csv from rao_model."""
    head = RAO_HEADER.split("\n")
    lines = [f"# {h}" for h in head[:-1]] + [head[-1]]
    lines += [",".join(f"{v:.9g}" for v in row) for row in rao_table()]
    path = directory / RAO_FILE
    path.write_text("\n".join(lines) + "\n")
    return path


def read_rao(path: Path | str = RAO_FILE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(omega (n_w,), beta_deg (n_b,), H (n_w, n_b, 3) complex) from a table in the RAO_HEADER layout: a name in
    data/ or a path. Raises ValueError for a table that is not a full, finite, ascending grid with beta 0..180."""
    p = Path(path)
    if not p.is_absolute() and not p.exists():
        p = coeffs.DATA / p
    rows = [ln for ln in p.read_text().splitlines() if ln and not ln.startswith("#")]
    arr = np.array([[float(x) for x in ln.split(",")] for ln in rows[1:]], dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 8 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{p}: expected 8 finite columns (omega, beta, 3 complex H)")
    w = np.unique(arr[:, 0])
    b = np.unique(arr[:, 1])
    if arr.shape[0] != w.size * b.size or b[0] != 0.0 or b[-1] != 180.0 or w[0] <= 0.0:
        raise ValueError(f"{p}: expected a full grid omega > 0 x beta 0..180 deg")
    order = np.lexsort((arr[:, 1], arr[:, 0]))
    a = arr[order].reshape(w.size, b.size, 8)
    H = a[:, :, 2::2] + 1j * a[:, :, 3::2]
    return w, b, H


class WaveMotion:
    """First-order motion of one run, on the components of the run's environment.

    ``at(t, psi_lf)`` returns (eta_wf earth frame [dN m, dE m, dpsi rad], nu_wf body [du m/s, dv m/s, dr rad/s]).
    Cost per call: two complex (3 x n_wave) products; the transfer functions are resampled per run on a 1-deg
    grid of relative directions (0..360, port side by symmetry) at the run's own omega_j.
    """

    def __init__(self, omega: np.ndarray, amp: np.ndarray, phase: np.ndarray, wave_from_deg: float,
                 scale: Sequence[float] = (1.0, 1.0, 1.0), rao_file: Path | str = RAO_FILE) -> None:
        self.omega = np.asarray(omega, dtype=float)
        self.amp = np.asarray(amp, dtype=float)
        self.phase = np.asarray(phase, dtype=float)
        self.wave_from_deg = float(wave_from_deg)
        sc = np.asarray(scale, dtype=float)
        if sc.shape != (3,) or not np.all(np.isfinite(sc)) or np.any(sc < 0.0):
            raise ValueError(f"waves.rao_scale = {list(scale)!r}: expected 3 finite numbers >= 0")
        w_tab, b_tab, H_tab = read_rao(rao_file)
        # resample: omega_j (linear, clamped at the table's ends), then beta on a 1-deg grid 0..180
        n = self.omega.size
        Hw = np.empty((b_tab.size, 3, n), dtype=complex)
        for ib in range(b_tab.size):
            for i in range(3):
                Hw[ib, i] = (np.interp(self.omega, w_tab, H_tab[:, ib, i].real)
                             + 1j * np.interp(self.omega, w_tab, H_tab[:, ib, i].imag))
        g = np.arange(0.0, 180.5, 1.0)
        half = np.empty((g.size, 3, n), dtype=complex)
        for i in range(3):
            for j in range(n):
                half[:, i, j] = (np.interp(g, b_tab, Hw[:, i, j].real) + 1j * np.interp(g, b_tab, Hw[:, i, j].imag))
        # port side: beta' = 360 - beta; surge symmetric, sway and yaw antisymmetric
        full = np.empty((361, 3, n), dtype=complex)
        full[:181] = half
        mirror = half[::-1][1:]                    # beta = 181..360 <- 179..0
        full[181:, 0] = mirror[:, 0]
        full[181:, 1] = -mirror[:, 1]
        full[181:, 2] = -mirror[:, 2]
        full *= sc[None, :, None]
        self._H = full
        self._Hw = full * (1j * self.omega)[None, None, :]
        self._A = self.amp.astype(complex)

    @classmethod
    def from_environment(cls, env: Any, scale: Sequence[float] = (1.0, 1.0, 1.0),
                         rao_file: Path | str = RAO_FILE) -> WaveMotion:
        """The first-order motion of the sea an ``environment.Environment`` drew (its wave components); a table
        name is looked up in the environment's vessel data directory first (vessels.py)."""
        p = Path(rao_file)
        data_dir = getattr(env, "data_dir", coeffs.DATA)
        if not p.is_absolute() and not p.exists() and (Path(data_dir) / p).exists():
            p = Path(data_dir) / p
        return cls(env.wave_omega, env.wave_amp, env.wave_phase, env.sea.wave_from_deg, scale, p)

    def elevation(self, t: float) -> float:
        """zeta(t) at the origin, m."""
        return float(np.sum(self.amp * np.cos(self.omega * t + self.phase)))

    def transfer(self, beta_deg: float) -> np.ndarray:
        """H (3, n_wave) at relative direction beta (deg, any value), linear between the 1-deg grid points."""
        g = beta_deg - 360.0 * math.floor(beta_deg / 360.0)
        i = min(int(g), 359)
        fr = g - i
        return self._H[i] + fr * (self._H[i + 1] - self._H[i])

    def at(self, t: float, psi_lf: float) -> tuple[list[float], list[float]]:
        """(eta_wf, nu_wf) at time t for the LF heading psi_lf (rad); eta_wf earth frame, nu_wf body axes."""
        g = self.wave_from_deg - psi_lf * 57.29577951308232
        g -= 360.0 * math.floor(g / 360.0)
        i = min(int(g), 359)
        fr = g - i
        p = self._A * np.exp(1j * (self.omega * t + self.phase))
        Ha, Hb = self._H[i], self._H[i + 1]
        x = ((Ha @ p) * (1.0 - fr) + (Hb @ p) * fr).real
        Wa, Wb = self._Hw[i], self._Hw[i + 1]
        xd = ((Wa @ p) * (1.0 - fr) + (Wb @ p) * fr).real
        c, s = math.cos(psi_lf), math.sin(psi_lf)
        bx, by = float(x[0]), float(x[1])
        return [c * bx - s * by, s * bx + c * by, float(x[2])], [float(xd[0]), float(xd[1]), float(xd[2])]

    def std(self, beta_deg: float) -> np.ndarray:
        """Standard deviation of the body-axis surge, sway (m) and yaw (rad) WF motion at a fixed relative
        direction: sqrt(sum_j A_j^2 |H_i|^2 / 2)."""
        H = self.transfer(beta_deg)
        return np.sqrt(0.5 * (np.abs(H) ** 2 * self.amp[None, :] ** 2).sum(axis=1))
