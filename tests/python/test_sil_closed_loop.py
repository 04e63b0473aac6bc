"""Closed-loop outcomes of the paper's scenarios, with stated tolerances, and determinism for a seed.

Tolerances: the section 4.1 runs are deterministic idealisations (tau_T = tau_c, no disturbance), so their
settle times are pinned within +-10 s of the values the report prints; sea-state runs are checked for the
outcome (settles / bounded / finite) rather than an exact number, since the stand-in environment sets them.
"""

from __future__ import annotations

import json

import numpy as np
from holdfast_sil import cli, metrics, sim
from holdfast_sil.scenario import load_scenario


def run(name, **over):
    return sim.run(load_scenario(name, over))


def test_sec41_sftc_settles_without_disturbance():
    r = run("sec41-sftc")
    m = metrics.from_result(r)
    assert 40.0 < m["settle_time_s"] < 65.0
    assert max(m["steady_max_abs_err"]) < 1e-3
    assert m["status_counts"] == {"0": len(r.t)}
    # IAE of a 10 m / 10 deg initial error with the paper's K1: between a pure exponential's 10/K1 bound and
    # half of it (the finite-time terms shorten it)
    assert 0.5 * 10 / 0.055 < m["iae"][0] < 10 / 0.055 * 1.1


def test_sec41_nitsm_settles_and_both_variants_agree():
    m = metrics.from_result(run("sec41-nitsm"))
    assert 45.0 < m["settle_time_s"] < 75.0
    rf = sim.run(load_scenario("sec41-sftc", {"duration_s": 120.0}), variant="float")
    rd = run("sec41-sftc", duration_s=120.0)
    # float32 controller against the double reference: same trajectory to within centimetres
    assert np.abs(rf.eta - rd.eta)[:, :2].max() < 0.05


def test_case1_ado_settles_and_estimates_the_load():
    r = run("case1-sftc-ado")
    m = metrics.from_result(r)
    assert m["settle_time_s"] is not None and m["settle_time_s"] < 100.0
    sel = r.t > 100
    # the ADO's estimate follows the true slowly varying load (correlation), to within its lag
    for i in range(3):
        c = np.corrcoef(r.out["d_hat"][sel, i], r.d[sel, i])[0, 1]
        assert c > 0.7, (i, c)


def test_case2_runs_are_bounded_and_the_fix_beats_the_paper_ads():
    paper = run("case2-ftc-ado-ads")
    fix = run("case2-ftc-ado-ads-clamp")
    for r in (paper, fix):
        assert np.all(np.isfinite(r.eta)) and np.all(np.isfinite(r.out["tau_c"]))
        assert r.f_act.max() <= 65e3 + 1e-6
        chi_max = np.asarray(r.scenario.ctrl_cfg["ads"]["chi_max"])
        assert np.all(np.abs(r.out["chi"]) <= chi_max + 1e-12)
    mp, mf = metrics.from_result(paper), metrics.from_result(fix)
    assert all(f < p for f, p in zip(mf["iae"][:2], mp["iae"][:2], strict=True))
    assert max(mf["steady_max_abs_err"][:2]) < 1.0


def test_thruster_failure_degrades_gracefully():
    r = run("case2-ftc-ado", duration_s=300.0,
            **{"thrusters.faults": [{"thruster": 0, "kind": "fail_zero", "t_s": 150.0, "report": True,
                                     "detect_s": 0.5}]})
    assert np.all(np.isfinite(r.eta))
    assert np.all(r.f_act[r.t > 150.05, 0] == 0.0)
    # commanded thrust of the failed, reported thruster is zero once detected
    assert np.all(r.out["f_cmd_N"][r.t >= 151.0, 0] == 0.0)
    assert np.abs(r.error()[r.t > 200, :2]).max() < 3.0


def test_runs_are_deterministic_for_a_seed():
    a = run("case2-ftc-ado-ads", duration_s=100.0)
    b = run("case2-ftc-ado-ads", duration_s=100.0)
    np.testing.assert_array_equal(a.eta, b.eta)
    np.testing.assert_array_equal(a.out["tau_c"], b.out["tau_c"])
    c = run("case2-ftc-ado-ads", duration_s=100.0, seed=99)
    assert not np.array_equal(a.d, c.d)


def test_closed_loop_is_converged_in_the_physics_step():
    a = run("case2-ftc-ado", duration_s=100.0)
    b = run("case2-ftc-ado", duration_s=100.0, physics_hz=200.0)
    d = np.abs(a.eta - b.eta)
    assert d[:, :2].max() < 0.02 and np.degrees(d[:, 2].max()) < 0.02


def test_cli_run_writes_metrics_json(tmp_path):
    out = tmp_path / "run"
    rc = cli.main(["run", "sec41-sftc", "--out", str(out), "--set", "duration_s=80", "--no-progress"])
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    for k in ("settle_time_s", "iae", "itse", "control_index", "steady_max_abs_err", "units"):
        assert k in m
    for k in ("iae", "itse", "control_index", "steady_max_abs_err"):
        assert len(m[k]) == 3
    assert (out / "timeseries.npz").exists()
    assert cli.main(["run", "no-such", "--out", str(out)]) == 2


def test_cli_record_option(tmp_path):
    from holdfast_sil import record
    rec = tmp_path / "rec.bin"
    rc = cli.main(["run", "sec41-sftc", "--out", str(tmp_path / "o"), "--set", "duration_s=2", "--record",
                   str(rec), "--no-progress"])
    assert rc == 0
    got = record.read(rec)
    # one STEP record per control step of the 2 s run (t = 0, 0.1, ..., 2.0), outputs from the double core
    assert len(got.steps) == 21 and got.source == record.SOURCE_DOUBLE
    res = run("sec41-sftc", duration_s=2.0)
    np.testing.assert_allclose(got.steps["tau_c"], res.out["tau_c"], rtol=1e-6, atol=1e-3)


def test_table_phases_keep_the_case2_run_within_its_tolerance():
    # sea.trig = "table" (docs/capability.md "Speed"): a different rounding of the environment's phases, which the
    # sliding-mode switching amplifies from 1e-14 to a few micrometres and newtons (measured on 500 s runs: position
    # 1.7e-6 m, thrust 1.6 N, azimuth 2.2e-5 rad at most), never to a different outcome
    a = run("case2-ftc-ado", duration_s=250.0)
    b = run("case2-ftc-ado", duration_s=250.0, **{"sea.trig": "table"})
    assert not np.array_equal(a.eta, b.eta)
    assert np.abs(a.eta - b.eta).max() < 1e-4
    assert np.abs(a.f_act - b.f_act).max() < 50.0
    assert np.abs(a.alpha_act - b.alpha_act).max() < 1e-3
    ma, mb = metrics.from_result(a), metrics.from_result(b)
    assert np.allclose(ma["steady_max_abs_err"], mb["steady_max_abs_err"], rtol=1e-4, atol=1e-6)


def test_a_run_uses_one_blas_thread_and_gives_the_pool_back(monkeypatch):
    # sim.run limits BLAS to one thread for the run (the environment's small products; a pool spins and takes the
    # core from the loop) and restores the process's setting afterwards
    from threadpoolctl import threadpool_info

    def blas_threads():
        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    before = blas_threads()
    seen = []
    real = sim.Environment

    def spy(*args, **kw):
        seen.append(blas_threads())
        return real(*args, **kw)

    monkeypatch.setattr(sim, "Environment", spy)
    run("case2-ftc-ado", duration_s=5.0)
    assert seen and seen[0] and all(n == 1 for n in seen[0])
    assert blas_threads() == before
