"""Vessel files (sil/holdfast_sil/vessels.py, docs/vessels.md) and the second vessel, the 76.2 m supply vessel.

Checks the vessel file against its published source (the Bis-system matrices of Fossen, Sagatun and Sorensen 1996
turned dimensional here by numpy, independently of the numbers typed into the file), the coefficient tables
against their models, the refusals of malformed vessel files, the environment's loads against the closed-form
current model on the vessel's own dimensions, and what a thruster failure does to the vessel in the SIL.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from holdfast_sil import coeffs, vessel_report, vessels
from holdfast_sil import config as cfgmod
from holdfast_sil.environment import Environment, SeaState
from holdfast_sil.scenario import ScenarioError, build, load_scenario

REPO = Path(__file__).resolve().parents[2]
SUPPLY = REPO / "config" / "vessels" / "supply76.toml"


def test_supply_vessel_model_is_the_published_bis_model() -> None:
    """M = m T^-1 Mbis T^-1, D = m sqrt(g/L) T^-1 Dbis T^-1, T = diag(1, 1, 1/L) (MSS supply.m)."""
    cfg = cfgmod.load(SUPPLY)
    m, L, g = 6000e3, 76.2, 9.81
    Mbis = np.array([[1.1274, 0, 0], [0, 1.8902, -0.0744], [0, -0.0744, 0.1278]])
    Dbis = np.array([[0.0358, 0, 0], [0, 0.1183, -0.0124], [0, -0.0041, 0.0308]])
    Tinv = np.diag([1.0, 1.0, L])
    np.testing.assert_allclose(np.array(cfg["model"]["M"]), m * Tinv @ Mbis @ Tinv, rtol=1e-8)
    np.testing.assert_allclose(np.array(cfg["model"]["D"]), m * math.sqrt(g / L) * Tinv @ Dbis @ Tinv, rtol=1e-8)


def test_supply_vessel_thrusters_follow_the_source_layout() -> None:
    """Four tunnels (x = 30, 22, -22, -30 m) and two mains (x = -L/2, y = +-8 m), no [vessel] in the controller."""
    cfg = cfgmod.load(SUPPLY)
    assert cfgmod.VESSEL_KEY not in cfg
    thr = cfg["alloc"]["thr"]
    assert cfg["alloc"]["n_thr"] == 6
    assert [t["kind"] for t in thr] == ["TUNNEL"] * 6
    assert [t["x_m"] for t in thr] == [30.0, 22.0, -22.0, -30.0, -38.1, -38.1]
    assert [t["y_m"] for t in thr] == [0.0, 0.0, 0.0, 0.0, 8.0, -8.0]
    assert [t["alpha_fixed_rad"] for t in thr] == [math.pi / 2] * 4 + [0.0, 0.0]
    assert [t["f_max_N"] for t in thr] == [200e3] * 4 + [799e3] * 2
    assert all(t["f_min_N"] < 0.0 for t in thr)
    assert len(cfg["alloc"]["Q"]) == len(cfg["alloc"]["U"]) == len(cfg["alloc"]["alpha_bias_rad"]) == 6


@pytest.mark.parametrize("name", ["paper", "supply76"])
def test_shipped_coefficient_tables_match_their_models(name: str) -> None:
    assert vessels.check_data(vessels.load_info(name)) == []


def test_paper_vessel_is_the_default() -> None:
    info = vessels.load_info("paper")
    assert info is vessels.PAPER and info.is_paper and info.data_dir == coeffs.DATA
    a = load_scenario("case2-ftc-ado")
    b = load_scenario("case2-ftc-ado", {"vessel": "paper"})
    assert a.vessel == b.vessel == vessels.PAPER
    assert a.ctrl_cfg == b.ctrl_cfg


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace("\n[vessel] ", "\n[vessel_x] ").replace("\n[vessel.geometry] ", "\n[vessel_x.geometry] "),
     "needs a [vessel] table"),
    (lambda s: s.replace("B_m = 18.0", "B_m = -18.0"), "vessel.geometry.B_m"),
    (lambda s: s.replace("a_n = 0.05\n", ""), "must give exactly"),
    (lambda s: s.replace('data = "supply76"', 'data = "../x"'), "vessel.data"),
    (lambda s: s.replace('name = "supply76"', 'name = "supply76"\ncolour = "red"'), "unknown keys"),
])
def test_malformed_vessel_files_are_refused(tmp_path: Path, edit: object, message: str) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(edit(SUPPLY.read_text()))  # type: ignore[operator]
    with pytest.raises(vessels.VesselError, match=message.replace("[", r"\[").replace("]", r"\]")):
        vessels.load_info(p)
    with pytest.raises(ScenarioError):
        build({"name": "x", "vessel": str(p)})


def test_unknown_vessel_names_the_available_ones() -> None:
    with pytest.raises(ScenarioError, match="available: paper, supply76"):
        load_scenario("supply76-case2", {"vessel": "titanic"})


def test_environment_reads_the_vessels_own_tables() -> None:
    """Current only, from the beam: Y = -1/2 rho Vc^2 c_yc L T (coeffs.py's model on the supply vessel's L, T)."""
    info = vessels.load_info("supply76")
    sea = SeaState(Hs_m=0.0, wind_kn=0.0, current_kn=2.0, current_from_deg=90.0, gusts=False)
    env = Environment(sea, 10.0, 0.01, 1, info.geom, info.data_dir)
    X, Y, N = env.load(0.0, 0.0)
    Vc = 2.0 * 1852.0 / 3600.0
    g = info.geom
    assert Y == pytest.approx(-0.5 * coeffs.RHO_WATER * Vc ** 2 * g.c_yc * g.L_m * g.T_m, rel=1e-8)  # tables: 9 digits
    assert abs(X) < 1e-6 * abs(Y)
    paper = Environment(sea, 10.0, 0.01, 1)
    assert paper.load(0.0, 0.0)[1] == pytest.approx(Y * (57.6 * 2.3) / (g.L_m * g.T_m), rel=1e-8)


def test_supply_vessel_holds_station_through_every_single_thruster_failure() -> None:
    """Case 2's sea, each of the six thrusters failed (reported) at 300 s: the vessel stays within 0.5 m and
    1 deg, the failed thruster delivers nothing, and the remaining ones take its load."""
    rows = vessel_report.run_vessel("supply76", n_jobs=2, bases=["supply76-case2"])["supply76-case2"]
    assert len(rows) == 7 and rows[0].failed is None
    for r in rows:
        assert r.finite
        assert r.max_pos_m < 0.5 and r.max_hdg_deg < 1.0 and r.end_pos_m < 0.1, r
    res = vessel_report.runner.run_many(vessel_report.jobs("supply76-case2")[5:6], n_jobs=1, progress=False)[0]
    k = res.t >= 310.0
    assert np.all(res.f_act[k, 4] == 0.0)                       # main 5 failed: no thrust
    assert np.mean(np.abs(res.f_act[k, 5])) > 25e3              # main 6 carries the surge load alone


def test_supply_vessel_beam_sea_worst_failure_is_reported_outside_dp2() -> None:
    """The beam sea is at the tunnels' limit: the report names a tunnel failure as the worst case and says the
    DP2 promise is not held (the honest verdict, docs/vessels.md), yet the vessel keeps station (no drift-off)."""
    rows = vessel_report.run_vessel("supply76", n_jobs=2, bases=["supply76-beam"])
    rs = rows["supply76-beam"]
    w = vessel_report.worst(rs)
    assert w.failed is not None and w.failed < 4                 # a tunnel, not a main
    assert rs[0].max_pos_m < w.max_pos_m < 10.0 and w.end_pos_m < 3.0
    md = "\n".join(vessel_report.section_md("supply76", rows))
    assert ("outside the DP2 promise" in md) == (w.max_pos_m > vessel_report.DP2_POS_M)


def test_gen_config_compiles_the_vessel_file(tmp_path: Path) -> None:
    """tools/gen_config.py on the vessel file gives C that the core accepts: dp_ctrl_init returns DP_OK."""
    out = tmp_path / "cfg.c"
    subprocess.run([sys.executable, str(REPO / "tools" / "gen_config.py"), str(SUPPLY), "--c", str(out)], check=True)
    main = tmp_path / "main.c"
    main.write_text('#include "dp_ctrl.h"\n#include <stdio.h>\nstatic dp_ctrl_t ctrl;\n'
                    "int main(void) {\n    dp_ctrl_cfg_t cfg;\n    dp_ctrl_default_cfg(&cfg);\n"
                    '    printf("%u %d\\n", (unsigned)cfg.alloc.n_thr, (int)dp_ctrl_init(&ctrl, &cfg));\n'
                    "    return 0;\n}\n")
    core = REPO / "firmware" / "core"
    exe = tmp_path / "a.out"
    srcs = [str(p) for p in sorted(core.glob("*.c"))]
    subprocess.run(["cc", "-std=c99", "-O1", "-DDP_REAL_DOUBLE=1", f"-I{core}", "-o", str(exe), str(main), str(out),
                    *srcs, "-lm"], check=True)
    got = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
    assert got == ["6", "0"]


# ---- the codec: the thruster protocol's DBC scaled for the vessel (holdfast_sil.dbc, tools/codegen/gen_dbc.py) ----

def test_gen_dbc_of_the_paper_ship_is_the_shipped_dbc(tmp_path: Path) -> None:
    out = tmp_path / "paper.dbc"
    subprocess.run([sys.executable, str(REPO / "tools" / "codegen" / "gen_dbc.py"),
                    str(REPO / "config" / "holdfast.toml"), str(out)], check=True, capture_output=True)
    assert out.read_bytes() == (REPO / "firmware" / "node" / "holdfast.dbc").read_bytes()


def test_supply_vessel_dbc_carries_each_thrusters_range() -> None:
    """cantools (strict) loads the vessel's DBC; each thrust signal carries 1.5 x the thruster's reach (MON-4)."""
    import cantools
    from holdfast_sil import dbc
    cfg = cfgmod.load(SUPPLY)
    factors = dbc.thrust_factors(cfg)
    assert factors == [10.0, 10.0, 10.0, 10.0, 40.0, 40.0, 5.0, 5.0]
    db = cantools.database.load_file(str(dbc.dbc_path(factors)), strict=True)
    for k, t in enumerate(cfg["alloc"]["thr"]):
        reach = max(t["f_max_N"], -t["f_min_N"])
        for msg, sig in ((f"THR{k + 1}_CMD", "THRUST_SP"), (f"THR{k + 1}_FB", "THRUST")):
            s = db.get_message_by_name(msg).get_signal_by_name(sig)
            assert s.scale == factors[k] and s.maximum >= 1.5 * reach and s.minimum <= -1.5 * reach
    # the frames round-trip a main propeller's full ahead thrust, which the shipped DBC cannot carry
    m = db.get_message_by_name("THR5_CMD")
    raw = m.encode({"CRC": 0, "COUNTER": 1, "ENABLE": 1, "THRUST_SP": 799000.0, "AZIMUTH_SP": 0.0})
    assert m.decode(raw)["THRUST_SP"] == 799000.0


def test_node_with_the_paper_codec_refuses_the_supply_vessel() -> None:
    """dp_node_init checks the thrusters against its compiled codec: DP_ERR_RANGE, not a silently clipped thrust."""
    from holdfast_sil.transport.node import load_node
    mod = load_node("double")  # the shipped DBC's codec
    ffi, lib = mod.ffi, mod.lib
    cfg = ffi.new("dp_node_cfg_t *")
    lib.dp_node_default_cfg(cfg)
    node = ffi.new("dp_node_t *")
    assert lib.dp_node_init(node, cfg, 1_000_000) == lib.DP_OK
    cfgmod.fill_cffi(cfg.ctrl, cfgmod.load(SUPPLY))
    assert lib.dp_node_init(node, cfg, 1_000_000) == lib.DP_ERR_RANGE
    # a parameter write that would leave the codec's range is refused the same way, and changes nothing
    lib.dp_node_default_cfg(cfg)
    assert lib.dp_node_init(node, cfg, 1_000_000) == lib.DP_OK
    assert lib.dp_node_param_set(node, b"THR1_FMAX", 120e3) == lib.DP_ERR_RANGE
    assert node.cfg.ctrl.alloc.thr[0].f_max_N == 65e3


def test_supply_vessel_over_the_wire() -> None:
    """The node (cffi, built with the vessel's DBC) and the SIL's thruster drives (cantools on the same DBC) over a
    python-can virtual bus, MAVLink nav: the manoeuvre of Case 2 needs a main propeller beyond the shipped DBC's
    163.8 kN, and the vessel still settles as in process."""
    from holdfast_sil import sim
    scn = load_scenario("supply76-case2", {"duration_s": 200.0})
    ref = sim.run(scn)
    r = sim.run(scn, transport="virtual")
    assert np.max(np.abs(r.f_act[:, 4])) > 200e3
    assert all(r.counters[f"node_thr{i}_available"] == 1 for i in range(6))
    e, e_ref = r.error()[-1], ref.error()[-1]
    assert math.hypot(e[0], e[1]) < 0.2 and math.hypot(e_ref[0], e_ref[1]) < 0.2


def test_supply_vessel_pid_gains_follow_the_pole_placement() -> None:
    """The PID law's gains (D-LAW-6) by the same procedure as the paper ship's, on this vessel's M and D."""
    cfg = cfgmod.load(SUPPLY)
    M = np.diag(np.array(cfg["model"]["M"]))
    D = np.diag(np.array(cfg["model"]["D"]))
    wn = np.array([0.15, 0.15, 0.25])
    Kp = M * wn ** 2
    np.testing.assert_allclose(cfg["law"]["pid_Kp"], Kp, rtol=2e-3)
    np.testing.assert_allclose(cfg["law"]["pid_Kd"], 2 * 2.0 * M * wn - D, rtol=2e-3)
    np.testing.assert_allclose(cfg["law"]["pid_Ki"], 0.03 * Kp * wn, rtol=2e-3)
