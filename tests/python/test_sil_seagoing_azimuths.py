"""At sea the four azimuths must not line up (D-SEA-6, docs/nav.md "Azimuths that line up").

With the paper's allocator cost, the azimuths are free to turn together after the direction of a small,
fluctuating demand. In some seas they line up, all four pointing the same way. The allocation then has no yaw
moment to spare, the thrusters saturate chasing the demand, and the ship loses its heading by several degrees.
The seagoing scenarios pull the azimuths toward an X pattern (U_bias, no bias thrust). These tests run two such
seas (seeds 44 and 46 of seagoing-hs25, found by a 50-seed survey) with and without the pull, and check what the
vessel does.
"""

from __future__ import annotations

import math

import pytest
from holdfast_sil import metrics, sim
from holdfast_sil.scenario import load_scenario

X_PATTERN = [-0.5235987755982988, 0.5235987755982988, -2.6179938779914944, 2.6179938779914944]


@pytest.mark.parametrize(("name", "seed"), [("seagoing-hs25-est-pid", 44), ("seagoing-hs25-est", 46)])
def test_without_the_pull_the_azimuths_line_up_and_the_heading_is_lost(name: str, seed: int) -> None:
    scn = load_scenario(name)
    assert scn.ctrl_cfg["alloc"]["U_bias"] == 20.0 and scn.ctrl_cfg["alloc"]["f_bias_N"] == 0.0
    assert scn.ctrl_cfg["alloc"]["alpha_bias_rad"] == pytest.approx(X_PATTERN)
    free = sim.run(load_scenario(name, {"seed": seed, "config.alloc.U_bias": 0.0}))
    held = sim.run(load_scenario(name, {"seed": seed}))
    mf = metrics.from_result(free)["at_sea"]
    mh = metrics.from_result(held)["at_sea"]
    # the paper's cost: the azimuths line up for a large part of the window and the heading goes (measured:
    # 59 % of the window and 18.4 deg p95 for the PID at seed 44; 44 % and 8.5 deg for the paper's law at seed 46)
    assert mf["azimuths_lined_up"] > 0.3
    assert mf["heading_p95_deg"] > 4.0
    # the pull: never lined up, the heading within the 50-seed survey's worst (1.12 deg)
    assert mh["azimuths_lined_up"] < 0.01
    assert mh["heading_p95_deg"] < 1.5
    assert mh["footprint_p95_m"] < 3.0


def test_a_weak_pull_does_not_part_azimuths_that_start_together_and_the_shipped_one_does() -> None:
    """The scenarios switch DP on with every azimuth at 0 deg (lined up, resultant 1.0). With U_bias = 1 (the weight
    these files shipped before) the pull kept spread azimuths apart but did not part four that start together: in
    seed 123 (outside the first survey's seeds 41-90) they turn together after the engage demand at their rate limit
    and the PID loses the heading (measured: 19.6 deg p95, lined up 53 % of the window). The same sea holds it when
    engaged with the azimuths at the pull's pattern (0.56 deg), and with the shipped U_bias = 20 from the lined-up
    engage (0.56 deg, never lined up). Over seeds 41-240 U_bias 1 lost the PID's heading in 9 of 200 seas, U_bias 20
    in none (docs/nav.md "Azimuths that line up")."""
    name, seed = "seagoing-hs25-est-pid", 123
    assert load_scenario(name).alpha0 == [0.0, 0.0, 0.0, 0.0]
    weak = {"seed": seed, "config.alloc.U_bias": 1.0}
    together = metrics.at_sea_of(sim.run(load_scenario(name, weak)))
    spread = metrics.at_sea_of(sim.run(load_scenario(name, {**weak, "initial.alpha_deg": [-30, 30, -150, 150]})))
    shipped = metrics.at_sea_of(sim.run(load_scenario(name, {"seed": seed})))
    assert together["azimuths_lined_up"] > 0.3 and together["heading_p95_deg"] > 5.0
    assert spread["azimuths_lined_up"] < 0.01 and spread["heading_p95_deg"] < 1.0
    assert shipped["azimuths_lined_up"] < 0.01 and shipped["heading_p95_deg"] < 1.0


@pytest.mark.parametrize(("name", "seed"), [("seagoing-hs40-est-pid", 73), ("seagoing-hs40-est", 87)])
def test_in_hs4_without_the_pull_the_azimuths_line_up_and_the_pull_at_full_weight_holds(name: str, seed: int) -> None:
    """Hs 4 m: the demand is above the default fade (25-50 % utilisation) much of the time. Without a pull the
    azimuths line up in every sea (seeds 41-200); the hs40 files pull toward -30/30/-90/90 deg at U_bias 20 up to
    100 % utilisation. Seeds 73 (PID) and 87 (the paper's law) are from the survey that chose it (docs/nav.md
    "Azimuths that line up"; measured: 24.5 deg / 43 % lined up and 28.4 deg / 58 % without; 1.65 and 1.66 deg with)."""
    scn = load_scenario(name)
    alloc = scn.ctrl_cfg["alloc"]
    assert alloc["U_bias"] == 20.0 and alloc["f_bias_N"] == 0.0
    assert (alloc["bias_util_on"], alloc["bias_util_off"]) == (1.0, 2.0)
    assert alloc["alpha_bias_rad"] == pytest.approx([-math.pi / 6, math.pi / 6, -math.pi / 2, math.pi / 2])
    free = metrics.at_sea_of(sim.run(load_scenario(name, {"seed": seed, "config.alloc.U_bias": 0.0})))
    held = metrics.at_sea_of(sim.run(load_scenario(name, {"seed": seed})))
    assert free["azimuths_lined_up"] > 0.3 and free["heading_p95_deg"] > 10.0 and free["footprint_p95_m"] > 8.0
    assert held["azimuths_lined_up"] < 0.05 and held["heading_p95_deg"] < 2.0 and held["footprint_p95_m"] < 4.5


def test_in_hs4_the_hs25_pattern_loses_the_ideal_runs_heading_and_the_athwartships_one_holds_it() -> None:
    """The hs25 files' pattern (aft pair at -150/150 deg) in Hs 4 m with ideal sensors, seed 41 (the report's sea):
    an aft thruster is turned through 160 deg in a gust and the heading goes (measured 4.97 deg p95, 3.35 m); the
    hs40 files' aft pair athwartships holds it (1.13 deg, 1.71 m)."""
    hs25 = {"sensors.ideal": True, "config.alloc.alpha_bias_rad": X_PATTERN}
    aft150 = metrics.at_sea_of(sim.run(load_scenario("seagoing-hs40-raw", hs25)))
    shipped = metrics.at_sea_of(sim.run(load_scenario("seagoing-hs40-raw", {"sensors.ideal": True})))
    assert aft150["heading_p95_deg"] > 4.0
    assert shipped["heading_p95_deg"] < 1.5 and shipped["footprint_p95_m"] < 2.5
