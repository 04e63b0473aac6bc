"""The run loop's plant (hull, environment look-up, thrusters) stepped in C: ``holdfast_sil._hf_plant``.

:class:`CPlant` is built from the Python objects (:class:`~.vessel.Vessel`, :class:`~.thrusters.Thrusters`,
:class:`~.environment.Environment`), which keep every set-up and validation; it then takes over their state and
steps one control period per call (sil/csrc/hf_plant.h). Its expressions are the Python ones in the same order,
so a run gives the same bits with either plant (tests/python/test_sil_plant_c.py); the Python classes stay the
readable reference. ``sim.run`` uses it when the module is built (``HOLDFAST_PLANT=python`` forces the Python
plant).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from .environment import Environment, NoEnvironment
from .thrusters import FAULT_KINDS, Thrusters
from .vessel import Vessel

try:
    from . import _hf_plant  # type: ignore[attr-defined]
except ImportError:  # not built (make pybind builds it)
    _hf_plant = None


def available() -> bool:
    """The C plant is built and not switched off by HOLDFAST_PLANT=python."""
    return _hf_plant is not None and os.environ.get("HOLDFAST_PLANT", "c") != "python"


class CPlant:
    """One run's plant in C. State: ``eta()``, ``nu()``, ``t``, ``f`` / ``alpha`` (cdata arrays, live)."""

    def __init__(self, ship: Vessel, thr: Thrusters, env: Environment | NoEnvironment) -> None:
        if _hf_plant is None:
            raise RuntimeError("holdfast_sil._hf_plant is not built (make pybind)")
        ffi, lib = _hf_plant.ffi, _hf_plant.lib
        self.ffi, self.lib = ffi, lib
        n = thr.n
        if n > lib.HF_PLANT_MAX_THR or len(thr.faults) > lib.HF_PLANT_MAX_FAULTS:
            raise ValueError(f"C plant: at most {lib.HF_PLANT_MAX_THR} thrusters and {lib.HF_PLANT_MAX_FAULTS} "
                             "faults")
        p = ffi.new("hf_plant_t *")
        self.p = p
        self._keep: list[Any] = []
        p.eta[0:3] = ship.eta
        p.nu[0:3] = ship.nu
        p.t = ship.t
        p.Minv[0:9] = list(ship._Minv)
        p.A[0:9] = list(ship._A)
        if isinstance(env, Environment):
            p.env_on = 1
            p.same_cw = 1 if env._cf == env._wf else 0
            p.same_ac = 1 if env._af == env._cf else 0
            p.n_grid = env._n
            p.inv_dt = env._inv_dt
            p.wf, p.cf, p.af = env._wf, env._cf, env._af
            p.qc = env._qc
            p.L = env._L
            # the arrays behind the Python plant's lists (same values; no list -> array conversion)
            p.qw = self._array(env.q_wind)
            p.Ex, p.Ey, p.En = (self._array(env.E_wave[:, c]) for c in range(3))
            lds = [np.asarray(ld, dtype=float) for ld in (env._wind_ld, env._cur_ld, env._dir_ld)]
            if not lds[0].shape == lds[1].shape == lds[2].shape or lds[0].shape[1] != 6:
                raise ValueError("C plant: direction tables of different shapes")
            p.n_ld = lds[0].shape[0]
            p.wind_ld, p.cur_ld, p.dir_ld = (self._array(ld) for ld in lds)
            ramp = getattr(env, "_ramp_g2", None)  # growing weather: load() scaled by w(t)^2 on the grid
            p.g2 = self.ffi.NULL if ramp is None else self._array(ramp)
        else:
            p.env_on = 0
        p.n_thr = n
        for i, s in enumerate(thr.specs):
            df_up, df_dn, T_f, T_a, wm, tunnel = thr._lim[i]
            p.f[i] = thr.f[i]
            p.alpha[i] = thr.alpha[i]
            p.x[i], p.y[i] = thr._x[i], thr._y[i]
            p.fmax[i], p.fmin[i] = thr._fmax[i], thr._fmin[i]
            p.fmax0[i], p.fmin0[i] = s.f_max_N, s.f_min_N
            p.df_up[i], p.df_dn[i], p.T_f[i], p.T_a[i], p.wmax[i] = df_up, df_dn, T_f, T_a, wm
            p.tunnel[i] = 1 if tunnel else 0
            p.dead[i] = 1 if thr._dead[i] else 0
            p.stuck[i] = 1 if thr._stuck[i] else 0
        p.n_saturated = thr.n_saturated
        pending = thr._pending  # sorted by time (stable), as Thrusters keeps them
        p.n_faults = len(pending)
        p.next_fault = 0
        for k, fl in enumerate(pending):
            p.fault_t[k] = fl.t_s
            p.fault_kind[k] = FAULT_KINDS.index(fl.kind)
            p.fault_thr[k] = fl.thruster
            p.fault_factor[k] = fl.factor
        self.n_thr = n
        # live views of the first n entries (slices of the struct's arrays, not copies): the loop hands them to
        # the link as thruster feedback, as the Python plant hands its in-place lists
        self.f = p.f[0:n]
        self.alpha = p.alpha[0:n]
        self._d = ffi.new("double[3]")
        self._tau = ffi.new("double[3]")
        self._fc = ffi.new("double[]", n)
        self._ac = ffi.new("double[]", n)

    def _array(self, values: Any) -> Any:
        arr = np.ascontiguousarray(np.asarray(values, dtype=np.float64)).ravel()
        self._keep.append(arr)
        return self.ffi.cast("const double *", self.ffi.from_buffer(arr))

    # ---- state
    @property
    def t(self) -> float:
        return float(self.p.t)

    @t.setter
    def t(self, value: float) -> None:
        self.p.t = value

    def eta(self) -> list[float]:
        e = self.p.eta
        return [e[0], e[1], e[2]]

    def nu(self) -> list[float]:
        v = self.p.nu
        return [v[0], v[1], v[2]]

    def f_list(self) -> list[float]:
        return list(self.p.f[0:self.n_thr])

    def alpha_list(self) -> list[float]:
        return list(self.p.alpha[0:self.n_thr])

    @property
    def n_saturated(self) -> int:
        return int(self.p.n_saturated)

    # ---- the loop's calls
    def apply_faults(self, t: float) -> None:
        self.lib.hf_plant_apply_faults(self.p, t)

    def load(self, t: float, psi: float) -> tuple[float, float, float]:
        d = self._d
        self.p.err = 0
        self.lib.hf_plant_load(self.p, t, psi, d)
        if self.p.err:
            raise IndexError(f"environment: t = {t} s is past the precomputed grid")
        return d[0], d[1], d[2]

    def tau(self) -> tuple[float, float, float]:
        tau = self._tau
        self.lib.hf_plant_tau(self.p, tau)
        return tau[0], tau[1], tau[2]

    def period(self, n_sub: int, h: float, use_thr: bool, tau0: tuple[float, float, float],
               f_cmd: Any = None, alpha_cmd: Any = None) -> None:
        """n_sub physics steps of h (hf_plant_period); f_cmd, alpha_cmd: the controller's commands (use_thr)."""
        fc, ac = self._fc, self._ac
        if use_thr:
            # copied (as the Python plant copies them into lists): the commands may be float32 (the float build)
            n = self.n_thr
            fc[0:n] = [f_cmd[i] for i in range(n)]
            ac[0:n] = [alpha_cmd[i] for i in range(n)]
        err = self.lib.hf_plant_period(self.p, n_sub, h, 1 if use_thr else 0, tau0, fc, ac)
        if err:
            raise IndexError(f"environment: t = {self.t} s is past the precomputed grid")


class PyPlant:
    """The same interface over the Python reference objects (Vessel, Thrusters, Environment.load)."""

    def __init__(self, ship: Vessel, thr: Thrusters, env: Environment | NoEnvironment) -> None:
        self.ship, self.thr = ship, thr
        self._load = env.load
        self.f = thr.f          # live lists: the thrusters update them in place
        self.alpha = thr.alpha

    @property
    def t(self) -> float:
        return self.ship.t

    @t.setter
    def t(self, value: float) -> None:
        self.ship.t = value

    def eta(self) -> list[float]:
        return self.ship.eta

    def nu(self) -> list[float]:
        return self.ship.nu

    def f_list(self) -> list[float]:
        return list(self.thr.f)

    def alpha_list(self) -> list[float]:
        return list(self.thr.alpha)

    @property
    def n_saturated(self) -> int:
        return self.thr.n_saturated

    def apply_faults(self, t: float) -> None:
        self.thr.apply_faults(t)

    def load(self, t: float, psi: float) -> tuple[float, float, float]:
        nu = self.ship.nu
        return self._load(t, psi, nu[0], nu[1], nu[2])

    def tau(self) -> tuple[float, float, float]:
        return self.thr.tau()

    def period(self, n_sub: int, h: float, use_thr: bool, tau0: tuple[float, float, float],
               f_cmd: Any = None, alpha_cmd: Any = None) -> None:
        ship, thr, load = self.ship, self.thr, self._load
        if use_thr:
            n = thr.n
            fc = [f_cmd[i] for i in range(n)]
            ac = [alpha_cmd[i] for i in range(n)]
            tau_j = tau0  # B(alpha) f of the thruster state just logged: the first physics step's force
            for j in range(n_sub):
                if j:
                    thr.apply_faults(ship.t)
                    tau_j = thr.tau()
                ship.step(h, tau_j, load)
                thr.step(h, fc, ac)
        else:
            for _ in range(n_sub):
                ship.step(h, tau0, load)


def make_plant(ship: Vessel, thr: Thrusters, env: Environment | NoEnvironment) -> CPlant | PyPlant:
    """The C plant when it is built (and not switched off), else the Python reference."""
    return CPlant(ship, thr, env) if available() else PyPlant(ship, thr, env)
