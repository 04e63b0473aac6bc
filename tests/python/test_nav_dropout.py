"""tools/nav_dropout.py, the measurement of what a GNSS dropout itself costs the vessel (docs/nav.md "A GNSS
dropout's own cost"), checked where it could be wrong: the two runs of a seed must be the same sea up to the
dropout (else the distance between the ships is not the dropout's), a sea without a dropout costs nothing, and the
figures it reads (the last fix before the gap, the first after it, the estimate's steps) are the right periods."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from holdfast_sil import sim
from holdfast_sil.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

import nav_dropout  # noqa: E402

SETS = {"duration_s": 262.0}


def test_the_cost_is_the_dropouts_own() -> None:
    rows = nav_dropout.measure("seagoing-hs25-dropout-est-pid", [41, 42], SETS, 50.0, 2)
    for r in rows:
        assert r["identical_before"] == 1.0          # the same sea, bit for bit, until the dropout
        assert 0.0 < r["cost_m"] < 10.0              # the gap moves the ship, and it stays on station
        assert r["est_growth_m"] > 0.0               # the estimate drifts while it predicts
        assert r["step_after_m"] > 0.0 and r["step_before_m"] > 0.0


def test_another_sea_is_told_apart_and_a_run_without_a_dropout_is_refused() -> None:
    a = sim.run(load_scenario("seagoing-hs25-dropout-est-pid", SETS))
    # a different sea (seed) as the "without" run: the tool's premise check sees it
    other = sim.run(load_scenario("seagoing-hs25-dropout-est-pid", {**SETS, "seed": 42,
                                                                     "sensors.gnss.dropouts": []}))
    assert nav_dropout.cost_of(a, other, 50.0)["identical_before"] == 0.0
    # a scenario without a dropout has nothing to measure: refused, not a cost of 0
    nodrop = sim.run(load_scenario("seagoing-hs25-dropout-est-pid", {**SETS, "sensors.gnss.dropouts": []}))
    with pytest.raises(SystemExit, match="no GNSS dropout"):
        nav_dropout.cost_of(nodrop, a, 50.0)
    # the last fix before the gap (200-210 s) and the first after it: the scenario's 1 Hz fixes at 199 and 210 s
    fresh = (np.asarray(a.info["inputs"]["meas_flags"], dtype=np.uint32) & 1) != 0
    assert not np.any(fresh & (a.t >= 200.0) & (a.t < 210.0))
    assert np.any(fresh & (a.t >= 199.0) & (a.t < 200.0)) and np.any(fresh & (a.t >= 210.0) & (a.t < 211.0))


def test_seeds_and_sets_parse_as_the_other_tools() -> None:
    assert nav_dropout.parse_seeds("41-43") == [41, 42, 43] and nav_dropout.parse_seeds("2") == [41, 42]
    assert nav_dropout.parse_sets(["config.nav.reacq_n=1", "sensors.gnss.dropouts=[[100.0, 130.0]]"]) == \
        {"config.nav.reacq_n": 1, "sensors.gnss.dropouts": [[100.0, 130.0]]}
