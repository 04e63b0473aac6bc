#!/usr/bin/env python3
"""Linear stability of the NITSM baseline, eq. (47) of Zhang et al., JMSE 2022, 10, 1034 (docs/deviations.md D-NITSM-1).

    nitsm_linear.py            print the eigenvalues for both signs of the k1 sigma term
    nitsm_linear.py --check    also exit 1 unless the printed sign is unstable and the corrected one stable

One surge axis of the paper's ship (M11 = 1.610242e6 kg, D11 = 659.397 N s/m) with the section 4.1 gains
(K1 = 0.055, k1 = 0.1, k3 = 0.1, k4 = 1), linearised: eps1 = 0, k2 = 0 (the sgn term has no linearisation; it
only adds a bounded switching action), no disturbance, d_hat = s_do = 0, station keeping (eta_d constant, psi = 0).

Continuous time, states (e, u, z = tau_s / M, I = int(e_v_dot + k4 e_v)):
    phi = -K1 e, phi_dot = -K1 u, tau_c = D u + M phi_dot + tau_s, M u_dot = tau_c - D u
    e_dot = u,  u_dot = -K1 u + z,  e_v = u + K1 e,  e_v_dot = u_dot - phi_dot = z
    z_dot = s k1 sigma - k3 (e_v_dot + k4 e_v) - k4 e_v_dot,  sigma = e_v_dot + k4 e_v + k3 I,  I_dot = e_v_dot + k4 e_v
with s = +1 as printed and s = -1 corrected. Discrete time, the firmware's sampled form at dt = 0.1 s: e_v_dot from
the model with tau_T = tau_c of the previous step, forward-Euler tau_s and I, the plant held over the period.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from scipy.linalg import expm

M, D = 1.610242e6, 6.59397e2
K1, k1, k3, k4 = 0.055, 0.1, 0.1, 1.0
DT = 0.1


def continuous(sign: float) -> np.ndarray:
    """A of x_dot = A x, x = (e, u, z, I)."""
    # rows written out from the docstring
    ev = np.array([K1, 1.0, 0.0, 0.0])       # e_v
    evd = np.array([0.0, 0.0, 1.0, 0.0])     # e_v_dot
    sigma = evd + k4 * ev + k3 * np.array([0.0, 0.0, 0.0, 1.0])
    A = np.zeros((4, 4))
    A[0] = [0.0, 1.0, 0.0, 0.0]
    A[1] = [0.0, -K1, 1.0, 0.0]
    A[2] = sign * k1 * sigma - k3 * (evd + k4 * ev) - k4 * evd
    A[3] = evd + k4 * ev
    return A


def discrete(sign: float) -> np.ndarray:
    """x_{k+1} = A x_k with x = (e, u, z, I, p), p = tau_c(k-1) / M, the firmware's sampling order."""
    d = D / M
    n = 5
    # signals at sample k as linear maps of x_k
    e = np.eye(n)[0]
    u = np.eye(n)[1]
    z = np.eye(n)[2]
    integ = np.eye(n)[3]
    p = np.eye(n)[4]
    phi_dot = -K1 * u
    tau_c = d * u + phi_dot + z                       # / M
    ev = u + K1 * e
    evd = p - d * u - phi_dot                         # M^-1 (tau_T - D u) - phi_dot
    sigma = evd + k4 * ev + k3 * integ
    z_next = z + DT * (sign * k1 * sigma - k3 * (evd + k4 * ev) - k4 * evd)
    i_next = integ + DT * (evd + k4 * ev)
    # plant over the period with tau_c held: d/dt (e, u) = [[0, 1], [0, -d]] (e, u) + [0, 1] tau_c / M
    Ac = np.array([[0.0, 1.0, 0.0], [0.0, -d, 1.0], [0.0, 0.0, 0.0]])
    Phi = expm(Ac * DT)
    eu_next = Phi[:2, :2] @ np.vstack([e, u]) + np.outer(Phi[:2, 2], tau_c)
    return np.vstack([eu_next[0], eu_next[1], z_next, i_next, tau_c])


def analyse() -> dict[str, dict[str, float]]:
    out = {}
    for name, sign in (("PRINTED (+k1 sigma)", 1.0), ("CORRECTED (-k1 sigma)", -1.0)):
        ev_c = np.linalg.eigvals(continuous(sign))
        ev_d = np.linalg.eigvals(discrete(sign))
        rho = float(np.max(np.abs(ev_d)))
        out[name] = {"max_re_cont": float(np.max(ev_c.real)), "spectral_radius": rho,
                     "rate_disc": float(np.log(rho) / DT), "eig_cont": ev_c}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    res = analyse()
    for name, r in res.items():
        eig = ", ".join(f"{z.real:+.4f}{z.imag:+.4f}j" for z in sorted(r["eig_cont"], key=lambda z: -z.real))
        print(f"{name:24s} continuous eigenvalues [{eig}] /s; sampled dt = {DT} s: spectral radius "
              f"{r['spectral_radius']:.6f} (rate {r['rate_disc']:+.4f} /s)")
    if args.check:
        pr, co = res["PRINTED (+k1 sigma)"], res["CORRECTED (-k1 sigma)"]
        ok = pr["max_re_cont"] > 0.05 and pr["spectral_radius"] > 1.0
        ok = ok and co["max_re_cont"] < 0.0 and co["spectral_radius"] < 1.0
        print("nitsm_linear: " + ("ok" if ok else "FAILED: expected printed unstable, corrected stable"))
        return 0 if ok else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
