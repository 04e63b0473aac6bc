"""Environment (eq. 45): spectrum energy against H1/3, Newman drift mean, gust variance, bounds, seeding."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from holdfast_sil import coeffs
from holdfast_sil.environment import (
    Environment,
    SeaState,
    davenport_spectrum,
    ittc_spectrum,
    sea_state_from,
)
from scipy.integrate import quad


@pytest.mark.parametrize("Hs,T1", [(1.5, 6.0), (2.5, 7.0)])
def test_ittc_spectrum_energy_matches_h13_and_mean_period(Hs, T1):
    m0 = quad(lambda w: ittc_spectrum(np.array([w]), Hs, T1)[0], 0, np.inf, limit=200)[0]
    m1 = quad(lambda w: w * ittc_spectrum(np.array([w]), Hs, T1)[0], 0, np.inf, limit=200)[0]
    # H1/3 = 4 sqrt(m0); T1 = 2 pi m0 / m1 (the ITTC spectrum's own definition of its period)
    assert 4 * math.sqrt(m0) == pytest.approx(Hs, rel=5e-3)
    assert 2 * math.pi * m0 / m1 == pytest.approx(T1, rel=1e-2)


@pytest.mark.parametrize("case", ["1", "2"])
def test_synthesised_sea_has_the_spectrum_energy(case):
    sea = sea_state_from({"case": case})
    env = Environment(sea, 10.0, 0.05, seed=3)
    band = quad(lambda w: ittc_spectrum(np.array([w]), sea.Hs_m, sea.T01_s)[0], sea.omega_min, sea.omega_max,
                limit=200)[0]
    comp = float((env.wave_amp ** 2).sum() / 2)  # variance of sum A_j cos(...)
    assert comp == pytest.approx(band, rel=0.03)
    full = sea.Hs_m ** 2 / 16
    assert band > 0.97 * full  # the band holds the spectrum's energy
    t = np.arange(0, 4 * 3600.0, 0.25)
    eta = np.zeros_like(t)
    for a, w, e in zip(env.wave_amp, env.wave_omega, env.wave_phase, strict=True):
        eta += a * np.cos(w * t + e)
    assert 4 * eta.std() == pytest.approx(sea.Hs_m, rel=0.05)


def test_mean_wave_drift_is_twice_the_spectral_integral():
    sea = sea_state_from({"case": "2"})
    env = Environment(sea, 3 * 3600.0, 0.5, seed=5)
    drift = coeffs.read_table("wave_drift_freq.csv")
    for i in range(3):
        ref = 2 * quad(lambda w, c=i + 1: ittc_spectrum(np.array([w]), sea.Hs_m, sea.T01_s)[0]
                       * np.interp(w, drift[:, 0], drift[:, c]), sea.omega_min, sea.omega_max, limit=200)[0]
        assert env.mean_wave_drift()[i] == pytest.approx(ref, rel=0.04)
        # Newman's slowly varying force averages to the same mean over a long record
        assert env.E_wave[:, i].mean() == pytest.approx(env.mean_wave_drift()[i], rel=0.12)


def test_gust_variance_matches_davenport():
    sea = sea_state_from({"case": "2"})
    env = Environment(sea, 6 * 3600.0, 0.5, seed=7)
    V10 = sea.wind_kn * 1852 / 3600
    band = quad(lambda f: davenport_spectrum(np.array([f]), V10)[0], sea.f_wind_min_hz, sea.f_wind_max_hz,
                limit=400)[0]
    assert float((env.wind_amp ** 2).sum() / 2) == pytest.approx(band, rel=0.05)
    # the whole Davenport spectrum integrates to 6 kappa V10^2; the band holds most of it
    assert band == pytest.approx(6 * sea.kappa * V10 ** 2, rel=0.15)
    assert env.V_wind.mean() == pytest.approx(V10, rel=0.05)


@pytest.mark.parametrize("case", ["1", "2"])
def test_loads_are_bounded_time_varying_and_seeded(case):
    sea = sea_state_from({"case": case})
    env = Environment(sea, 500.0, 0.01, seed=11)
    bound = env.bounds()
    rng = np.random.default_rng(0)
    ts = np.arange(0, 500, 0.05)
    psis = rng.uniform(-np.pi, np.pi, ts.size)
    d = np.array([env.load(t, p) for t, p in zip(ts, psis, strict=True)])
    assert np.all(np.abs(d) <= bound)
    fixed = np.array([env.load(t, 0.17) for t in ts])
    assert np.all(fixed.std(axis=0) > 0)  # time-varying on every axis
    again = Environment(sea, 500.0, 0.01, seed=11)
    np.testing.assert_array_equal(again.E_wave, env.E_wave)
    np.testing.assert_array_equal(again.V_wind, env.V_wind)
    other = Environment(sea, 500.0, 0.01, seed=12)
    assert not np.array_equal(other.E_wave, env.E_wave)


def test_load_directions_follow_the_coefficient_models():
    sea = SeaState(Hs_m=0.0, wind_kn=20.0, current_kn=0.0, gusts=False, wind_from_deg=90.0)
    env = Environment(sea, 1.0, 0.1, seed=1)
    g = coeffs.GEOM
    q = 0.5 * coeffs.RHO_AIR * (20 * 1852 / 3600) ** 2
    X, Y, N = env.load(0.0, 0.0)
    # wind from starboard beam: pushes to port, no surge, no moment (sin 2 gamma = 0)
    assert Y == pytest.approx(-q * g.c_y * g.A_L_m2, rel=1e-7)  # files hold 9 digits
    assert abs(X) < 1e-6 * abs(Y) and abs(N) < 1e-6 * abs(Y) * g.L_m
    # heading 45 deg: relative direction 45 deg
    X, Y, N = env.load(0.0, math.radians(45.0))
    assert X == pytest.approx(-q * g.c_x * g.A_F_m2 * math.cos(math.radians(45)), rel=1e-7)
    assert N == pytest.approx(q * g.c_n * g.A_L_m2 * g.L_m, rel=1e-7)


def test_shipped_coefficient_files_match_their_models():
    for name, arr in coeffs.tables().items():
        np.testing.assert_allclose(coeffs.read_table(name), arr, rtol=1e-8, atol=1e-12, err_msg=name)


def test_unknown_sea_keys_are_refused():
    with pytest.raises(ValueError):
        sea_state_from({"case": "1", "Hs": 3.0})
    with pytest.raises(ValueError):
        sea_state_from({"case": "9"})


def test_table_phases_give_the_exact_series_within_a_few_ulp():
    # sea.trig = "table" (angle addition from one chunk's table): the same series as the exact phases to rounding,
    # and not the same bits (a different computation, which is why it is opt-in). Against a reference in long
    # double (x87: 11 more bits for the phases and their sums) both paths are equally close along a 500 s run:
    # each carries the rounding of its phases, ulp(omega t), and the table adds nothing that accumulates.
    sea = sea_state_from({"case": "2"})
    ex = Environment(sea, 500.0, 0.01, seed=1)
    tb = Environment(dataclasses.replace(sea, trig="table"), 500.0, 0.01, seed=1)
    assert ex.E_wave.shape == tb.E_wave.shape == (50008, 3)
    scale = np.abs(ex.E_wave).max(axis=0)
    assert (np.abs(tb.E_wave - ex.E_wave) / scale).max() < 1e-12
    assert not np.array_equal(tb.E_wave, ex.E_wave)
    if np.finfo(np.longdouble).nmant >= 63:
        w, eps = ex.wave_omega.astype(np.longdouble), ex.wave_phase.astype(np.longdouble)
        cj = (ex.wave_amp[:, None] * np.sqrt(ex.wave_T0)).astype(np.longdouble)
        e_ex, e_tb = [], []
        for k in (0, 1, 2047, 2048, 12345, 25000, 40000, 50007):  # chunk edges, the middle, the end
            x = w * np.longdouble(ex.t_grid[k]) + eps
            re = (np.cos(x)[:, None] * cj).sum(axis=0)
            im = (np.sin(x)[:, None] * cj).sum(axis=0)
            ref = re * re + im * im
            e_ex.append(float(np.abs((ex.E_wave[k] - ref) / scale).max()))
            e_tb.append(float(np.abs((tb.E_wave[k] - ref) / scale).max()))
        assert max(e_ex) < 1e-13 and max(e_tb) < 1e-13
        assert max(e_tb) <= 2.0 * max(e_ex) + 1e-15
    assert np.abs(tb.V_wind - ex.V_wind).max() < 1e-12 * ex.V_wind.max()
    for t in (0.0, 123.45, 499.99):
        np.testing.assert_allclose(tb.load(t, 0.3, 0.1, -0.05, 0.001), ex.load(t, 0.3, 0.1, -0.05, 0.001),
                                   rtol=1e-11, atol=1e-6)


def test_trig_mode_is_validated_and_exact_by_default():
    assert SeaState().trig == "exact"
    assert sea_state_from({"case": "2"}).trig == "exact"
    assert sea_state_from({"case": "2", "trig": "table"}).trig == "table"
    with pytest.raises(ValueError, match="sea.trig"):
        sea_state_from({"case": "2", "trig": "fast"})
    with pytest.raises(ValueError, match="sea.trig"):
        SeaState(trig=1)  # type: ignore[arg-type]
