"""tools/nav_gain_trial.py: Kalman gains written into the core's estimator, checked where the trial can be wrong.

The trial's figures mean something only if the gains it writes are the ones it computed, in the units dp_nav uses,
and reach the estimator of the run. So: the map from a per-measurement gain to dp_nav's coefficients inverts
nav_bound's map of the configured gains exactly; a run given the configured coefficients back through the trial's
path is the run without it, to the bit; and a run given the Kalman coefficients of the yaw axis estimates the
heading better, by about what the bound's model predicts.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from holdfast_sil import metrics, sim
from holdfast_sil.link import InProcessLink
from holdfast_sil.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))
sys.path.insert(0, str(REPO / "tests" / "ref"))

import nav_bound as nb  # noqa: E402
import nav_gain_trial as trial  # noqa: E402
import nav_ref  # noqa: E402

SCN = "seagoing-hs25-est-pid"


@pytest.fixture(scope="module")
def world() -> dict:
    return nb.fit_world(SCN, None)


def _run(sets: dict, coeffs: dict | None):
    scn = load_scenario(SCN, sets)
    link = InProcessLink(scn.ctrl_cfg, len(scn.specs))
    try:
        if coeffs is not None:
            trial.set_coeffs(link, coeffs)
        return sim.run(scn, link=link)
    finally:
        link.close()


def _configured(world: dict) -> dict[int, tuple[float, ...]]:
    """The configured gains through the trial's map: nav_bound's per-measurement gain, mapped back."""
    M = np.asarray(world["M"], float)
    mh = 0.5 * (M[0, 0] + M[1, 1])
    out = {}
    for i, mass in enumerate((mh, mh, M[2, 2])):
        m = world["models"][i]
        L = nb.passive_gain(world["nav"], i, m.dt, m.n_per, world["M"], world["D"])
        out[i] = trial.coeffs_of_gain(L, m, world["nav"], mass)
    return out


def test_the_gain_map_inverts_the_configured_gains(world: dict) -> None:
    ref = nav_ref.Nav(cfg=world["nav"], M=world["M"], D=world["D"], dt=world["models"][0].dt)
    for i, c in _configured(world).items():
        np.testing.assert_allclose(c[:5], [ref.K11[i], ref.K12[i], ref.K2[i], ref.K3[i], ref.K4[i]], rtol=1e-12)


def test_the_configured_coefficients_written_back_give_the_same_run(world: dict) -> None:
    """The trial's path (InProcessLink, set_coeffs, sim.run) with the configured K's and beta is the plain run."""
    sets = {"duration_s": 60.0}
    plain = _run(sets, None)
    link = InProcessLink(load_scenario(SCN, sets).ctrl_cfg, 4)
    try:
        own = {i: tuple(float(getattr(link.state.nav, n)[i]) for n in trial.COEFFS) for i in range(3)}
    finally:
        link.close()
    # the map's K's agree with the state's to rounding: write the state's own, so the runs must agree to the bit
    for i, c in _configured(world).items():
        np.testing.assert_allclose(c[:5], own[i][:5], rtol=1e-12)
    again = _run(sets, own)
    assert np.array_equal(plain.eta, again.eta) and np.array_equal(plain.out["tau_c"], again.out["tau_c"])


def test_kalman_yaw_coefficients_reach_the_estimator_and_sharpen_the_heading(world: dict) -> None:
    """Seed 41, 250 s: the heading estimate's error p95 falls by about the third the bound's model predicts
    (over seeds 41-90: 0.204 -> 0.139 deg, docs/nav.md); the position estimate, not given new gains, stays."""
    sets = {"duration_s": 250.0}
    base = metrics.at_sea_of(_run(sets, None))["estimate_err_p95"]
    k = metrics.at_sea_of(_run(sets, trial.kalman_coeffs(world, (2,))))["estimate_err_p95"]
    print(f"\nestimate error p95: configured {base[0]:.3f} m {base[1]:.3f} deg, Kalman yaw {k[0]:.3f} m {k[1]:.3f} deg")
    assert k[1] < 0.8 * base[1]
    assert abs(k[0] - base[0]) < 0.15 * base[0]


def test_the_coefficients_are_refused_outside_wave_filter_mode() -> None:
    scn = load_scenario("case2-ftc-ado-ads-kchi-half")
    link = InProcessLink(scn.ctrl_cfg, len(scn.specs))
    try:
        with pytest.raises(ValueError, match="WAVE_FILTER"):
            trial.set_coeffs(link, {2: (0.0, 0.0, 1.0, 1.0, 1.0, 0.9)})
    finally:
        link.close()


@pytest.mark.parametrize("argv, msg", [
    (["--dofs", "3"], "--dofs"), (["--dofs", "22"], "--dofs"), (["--T-a", "-1"], "--T-a"),
    (["--T-a", "nan"], "--T-a"), (["--seeds", "50-41"], "empty"), (["--seeds", "x"], "expected"),
    (["--set", "seed"], "KEY=VALUE")])
def test_cli_refuses_bad_arguments(argv: list[str], msg: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        trial.main([SCN, *argv])
    assert exc.value.code == 2
    assert msg in capsys.readouterr().err
