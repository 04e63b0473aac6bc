"""Scenario -> cffi configuration -> dp_ctrl_init, for every shipped scenario and both arithmetic variants;
the in-process link releases what it allocates."""

from __future__ import annotations

import gc
import math

import pytest
from holdfast_sil import config
from holdfast_sil.link import InProcessLink, LinkError, load_core
from holdfast_sil.scenario import SCENARIO_DIR, ScenarioError, load_scenario

SCENARIOS = sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def read_back(cstruct, path):
    obj = cstruct
    for k in config._parse_path(path):
        obj = obj[k] if isinstance(k, int) else getattr(obj, k)
    return obj


@pytest.mark.parametrize("variant", ["double", "float"])
@pytest.mark.parametrize("name", SCENARIOS)
def test_every_scenario_configures_the_core(name, variant):
    scn = load_scenario(name)
    core = load_core(variant)
    cfg = core.ffi.new("dp_ctrl_cfg_t *")
    core.lib.dp_ctrl_default_cfg(cfg)
    n = config.fill_cffi(cfg, scn.ctrl_cfg)
    assert n > 100
    for path, value in config.flatten(scn.ctrl_cfg):
        want = value[2] if isinstance(value, tuple) else value
        got = read_back(cfg, path)
        assert got == pytest.approx(want, rel=1e-6 if variant == "float" else 1e-15), path
    st = core.ffi.new("dp_ctrl_t *")
    assert core.lib.dp_ctrl_init(st, cfg) == 0


def test_scenario_overrides_reach_plant_and_allocator():
    scn = load_scenario("case2-ftc-ado", {"thrusters.dalpha_max_deg_s": 20.0, "thrusters.df_N_s": 5e3})
    assert all(s.dalpha_max_rad_s == pytest.approx(math.radians(20.0)) for s in scn.specs)
    assert all(t["dalpha_max_rad_s"] == pytest.approx(math.radians(20.0)) for t in scn.ctrl_cfg["alloc"]["thr"])
    assert all(t["df_up_N_s"] == 5e3 and t["df_dn_N_s"] == 5e3 for t in scn.ctrl_cfg["alloc"]["thr"])


def test_bad_scenarios_are_refused():
    with pytest.raises(ScenarioError):
        load_scenario("no-such-scenario")
    with pytest.raises(ScenarioError):
        load_scenario("case2-ftc-ado", {"physics_hz": 33.0})  # not a multiple of 10 Hz
    with pytest.raises(ScenarioError):
        load_scenario("sec41-sftc", {"config.alloc_enable": 1})  # tau_c applied needs allocation off
    with pytest.raises(ScenarioError):
        load_scenario("case2-ftc-ado", {"config.law.kind": "LQG"})  # not a law kind
    with pytest.raises(ScenarioError):
        load_scenario("case2-ftc-ado", {"initial.eta": [1.0, float("nan"), 0.0]})


def test_init_refusal_is_reported():
    scn = load_scenario("case2-ftc-ado")
    bad = config.deep_merge(scn.ctrl_cfg, {"law": {"K1": [-1.0, 0.045, 0.035]}})
    with pytest.raises(LinkError, match="dp_ctrl_init"):
        InProcessLink(bad, 4)


def test_nan_nav_is_rejected_and_counted():
    scn = load_scenario("case2-ftc-ado")
    with InProcessLink(scn.ctrl_cfg, 4) as link:
        ok = link.exchange([20.0, 20.0, 0.0], [0.0] * 3, scn.eta_d, [0.0] * 4, [0.0] * 4, 0xF)
        assert ok in (0, -5)
        prev = [link.last_out.f_cmd_N[i] for i in range(4)]
        st = link.exchange([float("nan"), 20.0, 0.0], [0.0] * 3, scn.eta_d, [0.0] * 4, [0.0] * 4, 0xF)
        assert st == -2  # DP_ERR_NANINF
        assert [link.last_out.f_cmd_N[i] for i in range(4)] == prev
        assert link.counters()["n_rej_naninf"] == 1


def test_links_release_their_cffi_handles():
    scn = load_scenario("case2-ftc-ado")
    core = load_core("double")

    def live() -> int:
        gc.collect()
        return sum(1 for o in gc.get_objects() if isinstance(o, core.ffi.CData))

    for _ in range(3):  # warm caches
        InProcessLink(scn.ctrl_cfg, 4).close()
    before = live()
    for _ in range(50):
        with InProcessLink(scn.ctrl_cfg, 4) as link:
            link.exchange([20.0, 20.0, 0.0], [0.0] * 3, scn.eta_d, [0.0] * 4, [0.0] * 4, 0xF)
    assert live() <= before
