"""The plant in C (sil/csrc/hf_plant.c, holdfast_sil.plant.CPlant) against the Python reference plant.

The C plant exists for speed only (docs/capability.md, "Speed"): every run must give the same bits with either.
Checked here on whole closed-loop runs (the paper's sections 4.1 and 4.2, thruster faults of every kind, a
seagoing run with sensors and waves), on the environment's precomputed series, and on refusals.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from holdfast_sil import environment, plant, scenario, sim
from holdfast_sil.environment import Environment, SeaState
from holdfast_sil.thrusters import Thrusters, ThrusterSpec
from holdfast_sil.vessel import Vessel


def test_the_c_plant_is_built():
    """make pybind builds it with the firmware's modules; without it every run falls back to the Python plant."""
    assert plant.available(), "holdfast_sil._hf_plant is not built (make pybind), or HOLDFAST_PLANT=python is set"

FIELDS = ("t", "eta", "nu", "d", "tau_hull", "f_act", "alpha_act", "status")


def _both(monkeypatch: pytest.MonkeyPatch, name: str, overrides: dict,
          variant: str = "double") -> tuple[sim.Result, sim.Result]:
    scn = scenario.load_scenario(name, overrides)
    monkeypatch.setenv("HOLDFAST_PLANT", "python")
    ref = sim.run(scn, variant=variant)
    monkeypatch.setenv("HOLDFAST_PLANT", "c")
    assert plant.available()
    fast = sim.run(scn, variant=variant)
    return ref, fast


def _assert_identical(ref: sim.Result, fast: sim.Result) -> None:
    for f in FIELDS:
        assert np.array_equal(getattr(ref, f), getattr(fast, f)), f
    for k in ref.out:
        assert np.array_equal(ref.out[k], fast.out[k]), k
    assert ref.info["thr_saturated_steps"] == fast.info["thr_saturated_steps"]


@pytest.mark.parametrize("name, overrides", [
    ("sec41-sftc", {"duration_s": 20.0}),                 # tau_c acts directly, no environment
    ("case2-ftc-ado-ads", {"duration_s": 40.0}),          # the paper's 4.2: thrusters, Case 2 sea
    ("case1-sftc-ado", {"duration_s": 40.0}),
    ("case2-ftc-ado-ads-kchi-half-rev", {"duration_s": 30.0}),  # reversible thrust (f_min < 0)
    ("case2-ftc-ado-ads-kchi-half", {"duration_s": 40.0, "thrusters.faults": [
        {"thruster": 0, "kind": "fail_zero", "t_s": 5.03},
        {"thruster": 1, "kind": "stuck_azimuth", "t_s": 10.0, "report": True, "detect_s": 1.0},
        {"thruster": 2, "kind": "reduced_thrust", "t_s": 20.01, "factor": 0.3}]}),
    ("seagoing-hs25-est", {"duration_s": 30.0}),          # sensors, first-order waves, the estimator
    ("conseq-growing", {"duration_s": 30.0, "sea.ramp_t0_s": 5.0, "sea.ramp_t1_s": 25.0}),  # growing weather
])
def test_runs_are_bit_identical_with_either_plant(monkeypatch, name, overrides):
    ref, fast = _both(monkeypatch, name, overrides)
    _assert_identical(ref, fast)
    assert np.all(np.isfinite(fast.eta)) and fast.t[-1] > 19.0


def test_float_build_commands_are_taken_as_the_python_plant_takes_them(monkeypatch):
    """The float build's commands are float32 arrays: both plants widen them to double the same way."""
    ref, fast = _both(monkeypatch, "case2-ftc-ado-ads", {"duration_s": 20.0}, variant="float")
    _assert_identical(ref, fast)


def test_saturation_count_and_faults_match_step_by_step(monkeypatch):
    """One command beyond f_max on every step (counted), faults between sub-steps, both plants in lockstep."""
    specs = [ThrusterSpec(x_m=x, y_m=y) for x, y in ((30.0, 5.0), (30.0, -5.0), (-30.0, 5.0), (-30.0, -5.0))]
    from holdfast_sil.thrusters import Fault
    faults = [Fault(thruster=3, kind="reduced_thrust", t_s=0.33, factor=0.5),
              Fault(thruster=0, kind="fail_zero", t_s=0.21), Fault(thruster=2, kind="stuck_azimuth", t_s=0.5)]
    sea = SeaState(Hs_m=2.5, T01_s=7.0, wind_kn=20.0, current_kn=1.0, wind_from_deg=40.0, wave_from_deg=200.0,
                   current_from_deg=10.0)
    M = [[5.3e6, 0, 0], [0, 8.3e6, 0], [0, 0, 3.7e9]]
    D = [[5.0e4, 0, 0], [0, 2.7e5, -4.4e6], [0, -4.4e6, 4.2e8]]

    def make():
        env = Environment(sea, 3.0, 0.01, seed=7)
        return (Vessel(M, D, (1.0, -2.0, 3.0), (0.1, 0.0, 0.01)),
                Thrusters(specs=specs, faults=list(faults), f=[1e4, 2e4, 3e4, 6e4], alpha=[0.1, 3.0, -3.1, 1.0]),
                env)
    py = plant.PyPlant(*make())
    cp = plant.CPlant(*make())
    f_cmd = [70e3, -5e3, 30e3, 65e3]
    a_cmd = [3.1, -3.1, 0.5, -2.0]
    for k in range(25):
        t = 0.1 * k
        for pl in (py, cp):
            pl.t = t
            pl.apply_faults(t)
        assert py.eta() == cp.eta() and py.nu() == cp.nu()
        assert py.f_list() == cp.f_list() and py.alpha_list() == cp.alpha_list()
        assert py.load(t, py.eta()[2]) == cp.load(t, cp.eta()[2])
        tau0 = py.tau()
        assert tau0 == cp.tau()
        py.period(5, 0.02, True, tau0, f_cmd, a_cmd)
        cp.period(5, 0.02, True, tau0, f_cmd, a_cmd)
    assert py.n_saturated == cp.n_saturated > 0  # thruster 0 commanded beyond f_max until it fails
    assert py.f_list()[0] == 0.0 and cp.f_list()[0] == 0.0


def test_environment_series_are_bit_identical(monkeypatch):
    sea = SeaState(Hs_m=4.0, T01_s=8.5, wind_kn=35.0, current_kn=1.5)
    monkeypatch.setenv("HOLDFAST_PLANT", "python")
    ref = Environment(sea, 40.0, 0.01, seed=11)
    monkeypatch.setenv("HOLDFAST_PLANT", "c")
    fast = Environment(sea, 40.0, 0.01, seed=11)
    assert environment._c_trig() is not None
    assert np.array_equal(ref.E_wave, fast.E_wave)
    assert np.array_equal(ref.V_wind, fast.V_wind)
    assert np.any(ref.E_wave != 0.0) and np.std(ref.V_wind) > 0.0


def test_a_time_past_the_grid_is_refused_by_both(monkeypatch):
    sea = SeaState(Hs_m=1.0, wind_kn=10.0)
    spec = [ThrusterSpec(x_m=0.0, y_m=0.0)]
    M = [[1e6, 0, 0], [0, 1e6, 0], [0, 0, 1e9]]
    D = [[1e4, 0, 0], [0, 1e4, 0], [0, 0, 1e7]]
    env = Environment(sea, 1.0, 0.01, seed=1)
    t_end = env._n * env.dt_grid
    cp = plant.CPlant(Vessel(M, D), Thrusters(specs=spec), env)
    py = plant.PyPlant(Vessel(M, D), Thrusters(specs=spec), env)
    for pl in (py, cp):
        with pytest.raises(IndexError):
            pl.load(t_end + 1.0, 0.0)
    cp.t = t_end - 0.01
    before = cp.eta()
    with pytest.raises(IndexError):
        cp.period(3, 0.02, True, (0.0, 0.0, 0.0), [0.0], [0.0])
    assert all(math.isfinite(x) for x in cp.eta()) and len(before) == 3
