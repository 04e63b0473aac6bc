#!/usr/bin/env python3
"""Fit the polynomial coefficients of firmware/core/dp_mathf.c (run by hand; the result is committed there).

    mathf_coeffs.py [--c]

Each kernel of dp_mathf.c is a polynomial in float32 on a short interval. This script fits every one for the
smallest maximum *relative* error of the whole function (not of the polynomial part alone) with Lawson's
iteratively reweighted least squares on 4,000 Chebyshev points, then rounds the coefficients to float32 one at a
time, the lowest order first, refitting the higher ones after each rounding (so that the rounding of an early
coefficient is absorbed by the later ones). It prints, per kernel, the approximation error in float32 ulp of the
result (the polynomial evaluated in float64 with the rounded coefficients: the error of the formula, before the
float32 evaluation adds its own; tests/c/test_mathf.c measures the whole function). With --c it prints the C
definitions as dp_mathf.c has them.

Kernels (z = t^2):
    sin(r) = r + r^3 P(z),            |r| <= pi/4,     3 coefficients
    cos(r) = 1 - z/2 + z^2 Q(z),      |r| <= pi/4,     3 coefficients
    atan(t) = t - t^3 A(z),           |t| <= 7/16,     5 coefficients
    log(m) = 2s + 2s^3 R(z),          |s| <= 0.1716 (s = (m-1)/(m+1), m in [sqrt(2)/2, sqrt(2)]),  4 coefficients
    exp(r) = 1 + r + r^2 E(r),        |r| <= 0.35,     5 coefficients (E is in r, not z)
"""

from __future__ import annotations

import argparse

import numpy as np

ULP = 2.0 ** -23  # ulp of a float32 in [1, 2); relative error e is e / 2^-24 half-ulps, e / 2^-23 ulps at worst


def lawson(basis: np.ndarray, target: np.ndarray, weight: np.ndarray, iters: int = 200) -> np.ndarray:
    """Minimax (max |weight * (basis @ c - target)|) by Lawson's reweighted least squares."""
    lw = np.ones(len(target)) / len(target)
    c = np.zeros(basis.shape[1])
    for _ in range(iters):
        sw = np.sqrt(lw) * weight
        c, *_ = np.linalg.lstsq(basis * sw[:, None], target * sw, rcond=None)
        err = np.abs(weight * (basis @ c - target))
        lw = lw * err
        s = lw.sum()
        if not s > 0:
            break
        lw /= s
    return c


def fit_rounded(x: np.ndarray, powers: list[int], target: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Fit sum c_k x^p_k to target; round c_0 to float32, refit the rest, round c_1, ... (lowest order first)."""
    fixed: list[float] = []
    for k in range(len(powers)):
        rest = powers[k:]
        basis = np.stack([x ** p for p in rest], axis=1)
        t = target - sum(c * x ** p for c, p in zip(fixed, powers[:k], strict=True))
        c = lawson(basis, t, weight)
        fixed.append(float(np.float32(c[0])))
    return np.array(fixed, dtype=np.float64)


def cheb(lo: float, hi: float, n: int = 4000) -> np.ndarray:
    k = np.arange(n)
    return 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.cos((2 * k + 1) * np.pi / (2 * n))


def kernels() -> dict[str, tuple[np.ndarray, float]]:
    out: dict[str, tuple[np.ndarray, float]] = {}
    # sin: P(z) = (sin r - r) / r^3; relative error of sin = r^3 dP / sin r
    r = cheb(1e-4, np.pi / 4 * (1 + 1e-6))
    z = r * r
    c = fit_rounded(z, [0, 1, 2], (np.sin(r) - r) / r ** 3, r ** 3 / np.sin(r))
    approx = r + r ** 3 * sum(ck * z ** k for k, ck in enumerate(c))
    out["sin"] = (c, float(np.max(np.abs(approx / np.sin(r) - 1))))
    # cos: Q(z) = (cos r - 1 + z/2) / z^2
    c = fit_rounded(z, [0, 1, 2], (np.cos(r) - 1 + z / 2) / z ** 2, z ** 2 / np.cos(r))
    approx = 1 - z / 2 + z ** 2 * sum(ck * z ** k for k, ck in enumerate(c))
    out["cos"] = (c, float(np.max(np.abs(approx / np.cos(r) - 1))))
    # atan: A(z) = (t - atan t) / t^3
    t = cheb(1e-4, 7.0 / 16.0 * (1 + 1e-6))
    z = t * t
    c = fit_rounded(z, [0, 1, 2, 3, 4], (t - np.arctan(t)) / t ** 3, t ** 3 / np.arctan(t))
    approx = t - t ** 3 * sum(ck * z ** k for k, ck in enumerate(c))
    out["atan"] = (c, float(np.max(np.abs(approx / np.arctan(t) - 1))))
    # log: R(z) = (atanh(s) - s) / s^3 (log m = 2 atanh s); relative to log m
    s = cheb(1e-4, 0.1716 * (1 + 1e-4))
    z = s * s
    c = fit_rounded(z, [0, 1, 2, 3], (np.arctanh(s) - s) / s ** 3, s ** 3 / np.arctanh(s))
    approx = 2 * s + 2 * s ** 3 * sum(ck * z ** k for k, ck in enumerate(c))
    out["log"] = (c, float(np.max(np.abs(approx / (2 * np.arctanh(s)) - 1))))
    # exp: E(r) = (e^r - 1 - r) / r^2
    r = cheb(-0.35, 0.35)
    r = r[np.abs(r) > 1e-6]
    c = fit_rounded(r, [0, 1, 2, 3, 4], np.expm1(r) / r ** 2 - 1 / r, r ** 2 / np.exp(r))
    approx = 1 + r + r ** 2 * sum(ck * r ** k for k, ck in enumerate(c))
    out["exp"] = (c, float(np.max(np.abs(approx / np.exp(r) - 1))))
    return out


NAMES = {"sin": "S", "cos": "C", "atan": "A", "log": "L", "exp": "E"}


def c_hex(v: float) -> str:
    """A float32 value as a C99 hexadecimal literal with the f suffix (no trailing zero digits)."""
    mant, exp = float(v).hex().split("p")
    return f"{mant.rstrip('0').rstrip('.')}p{exp}f"


def main() -> int:
    ap = argparse.ArgumentParser(description="fit the float32 kernels of dp_mathf.c")
    ap.add_argument("--c", action="store_true", help="print the C definitions")
    args = ap.parse_args()
    for name, (c, err) in kernels().items():
        print(f"/* {name}: approximation error {err / ULP:.4f} ulp (relative {err:.3e}) */")
        for k, ck in enumerate(c):
            v = np.float32(ck)
            if args.c:
                print(f"#define MF_{NAMES[name]}{k} ({c_hex(float(v))}) /* {float(v):.9e} */")
            else:
                print(f"  {NAMES[name]}{k} = {float(v):.9e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
