"""Metrics against closed-form integrals of synthetic signals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from holdfast_sil import metrics


def test_iae_itse_and_control_index_of_exponential_decay():
    t = np.arange(0, 600.0001, 0.01)
    T = 20.0
    e0 = np.array([10.0, 5.0, math.radians(10.0)])
    e = e0 * np.exp(-t / T)[:, None]
    tau = np.tile([10e3, -20e3, 5e3], (t.size, 1))
    m = metrics.compute(t, e, tau, tau)
    H = 500.0
    e0d = np.array([10.0, 5.0, 10.0])  # e_psi in degrees
    iae = e0d * T * (1 - math.exp(-H / T))
    # int_0^H t e0^2 exp(-2t/T) dt = e0^2 (T/2)^2 [1 - exp(-2H/T)(1 + 2H/T)]
    itse = e0d ** 2 * (T / 2) ** 2 * (1 - math.exp(-2 * H / T) * (1 + 2 * H / T))
    np.testing.assert_allclose(m["iae"], iae, rtol=1e-5)
    np.testing.assert_allclose(m["itse"], itse, rtol=1e-5)
    np.testing.assert_allclose(m["control_index"], [100 * H, 400 * H, 25 * H], rtol=1e-9)
    np.testing.assert_allclose(m["control_index_alt"], np.array([10, 20, 5]) * H ** 3 / 3, rtol=1e-6)
    assert m["horizon_s"] == 500.0
    assert m["alloc_residual_max"] == [0.0, 0.0, 0.0]
    assert m["units"]["iae"].startswith("[m s")


def test_settle_time_and_steady_error():
    t = np.arange(0, 500.0001, 0.1)
    e = np.zeros((t.size, 3))
    e[:, 0] = np.where(t < 40.0, 1.0, 0.05)
    e[:, 2] = np.radians(np.where(t < 75.0, 0.5, 0.01))
    m = metrics.compute(t, e, np.zeros_like(e), np.zeros_like(e))
    assert m["settle_time_s"] == pytest.approx(75.0)
    assert m["settle_time_axis_s"][0] == pytest.approx(40.0)
    assert m["settle_time_axis_s"][1] == 0.0
    np.testing.assert_allclose(m["steady_max_abs_err"], [0.05, 0.0, 0.01], atol=1e-12)
    e[-1, 1] = 0.2  # out of the band at the very end: never settled
    m = metrics.compute(t, e, np.zeros_like(e), np.zeros_like(e))
    assert m["settle_time_s"] is None


def test_residual_and_chattering():
    t = np.arange(0, 10.0001, 0.1)
    tc = np.zeros((t.size, 3))
    tc[::2, 0] = 100.0  # alternates 100, 0: |delta| = 100 every step
    tT = tc * 0.5
    m = metrics.compute(t, np.zeros((t.size, 3)), tc, tT)
    assert m["chattering"][0] == pytest.approx(100.0)
    assert m["alloc_residual_max"][0] == pytest.approx(50.0)
    assert m["alloc_residual_mean"][0] == pytest.approx(50.0 * (t.size + 1) // 2 / t.size)
