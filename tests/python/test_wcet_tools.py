"""Tests of the WCET tooling: the recording format, the link checks, the stack analysis, the counter model and a
small end-to-end replay of the real step on the Cortex-M4F image in QEMU against the host float32 build."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from holdfast_sil import config as cfgmod
from holdfast_sil import record as rec
from holdfast_sil.link import load_core

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools" / "wcet"))

import qemu  # noqa: E402
import stack  # noqa: E402
import symcheck  # noqa: E402

ARM = ["-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-mthumb", "-O2"]


def need(*tools: str) -> None:
    """The Cortex-M tools make deps installs (tools/deps/apt.txt): missing is a failure, not a skip."""
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        pytest.fail(f"{', '.join(missing)} not found: `make deps` installs them (tools/deps/apt.txt)")


def closed_loop(core, n_steps: int, recorder: rec.Recorder | None, seed: int = 3):
    """A small closed loop with the default configuration: the thrusters follow their commands, the ship is
    displaced and drifts; every step's in/out structs go to the recorder."""
    ffi, lib = core.ffi, core.lib
    cfg = ffi.new("dp_ctrl_cfg_t *")
    lib.dp_ctrl_default_cfg(cfg)
    ctrl = ffi.new("dp_ctrl_t *")
    assert lib.dp_ctrl_init(ctrl, cfg) == 0
    cin = ffi.new("dp_ctrl_in_t *")
    cout = ffi.new("dp_ctrl_out_t *")
    n = cfg.alloc.n_thr
    rng = np.random.default_rng(seed)
    outs = []
    for k in range(n_steps):
        cin.eta[0], cin.eta[1], cin.eta[2] = 20.0 - 0.05 * k, -10.0 + 0.02 * k, 0.3
        cin.nu[0], cin.nu[1], cin.nu[2] = rng.normal(0, 0.05), rng.normal(0, 0.05), 0.0
        for i in range(n):
            cin.f_fb_N[i] = cout.f_cmd_N[i]
            cin.alpha_fb_rad[i] = cout.alpha_cmd_rad[i]
        cin.avail_mask = (1 << n) - 1 if k != n_steps // 2 else 0b0111
        # the estimator's measurement fields (read in WAVE_FILTER mode only): recorded as given
        cin.meas_flags = k % 4
        cin.pos_lag_s = 0.2 if k % 10 == 0 else 0.0
        cin.hdg_lag_s = 0.01 * (k % 3)
        st = lib.dp_ctrl_step(ctrl, cin, cout)
        outs.append((st, [cout.f_cmd_N[i] for i in range(n)], cout.alloc_iter))
        if recorder is not None:
            recorder.append(cin, cout, status=st)
    return n, outs


# ---- recording format -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("variant", ["double", "float"])
def test_recorder_round_trip(tmp_path: Path, core, variant: str) -> None:
    path = tmp_path / "r.hfrec"
    with rec.Recorder(path, 4, ctrl_cfg=cfgmod.load()) as r:
        r.init()
        n, outs = closed_loop(core, 40, r)
    got = rec.read(path)
    assert got.n_thr == n == 4
    assert got.source == (rec.SOURCE_DOUBLE if core.ffi.sizeof("dp_real_t") == 8 else rec.SOURCE_FLOAT)
    assert got.records["kind"][0] == rec.KIND_INIT
    steps = got.steps
    assert len(steps) == 40
    assert steps.dtype.itemsize == 140 + 16 * 4
    np.testing.assert_array_equal(steps["status"], [o[0] for o in outs])
    np.testing.assert_array_equal(steps["alloc_iter"], [o[2] for o in outs])
    np.testing.assert_allclose(steps["f_cmd_N"], np.array([o[1] for o in outs], dtype=np.float32), rtol=0)
    assert steps["avail_mask"][20] == 0b0111 and steps["avail_mask"][0] == 0b1111
    np.testing.assert_array_equal(steps["meas_flags"], np.arange(40) % 4)
    np.testing.assert_array_equal(steps["pos_lag_s"], np.where(np.arange(40) % 10 == 0, np.float32(0.2), 0))
    np.testing.assert_array_equal(steps["hdg_lag_s"], (0.01 * (np.arange(40) % 3)).astype(np.float32))
    version = int.from_bytes(path.read_bytes()[8:10], "little")
    assert version == rec.VERSION == 2
    # the stored configuration is the float32 dp_ctrl_cfg_t the host would run with
    assert len(got.cfg) == load_core("float").ffi.sizeof("dp_ctrl_cfg_t")


def test_recording_rejects_malformed(tmp_path: Path) -> None:
    rows = rec.new_records(3, 4)
    p = tmp_path / "x.hfrec"
    rec.write(p, 4, rows)
    assert len(rec.read(p).records) == 3
    data = p.read_bytes()
    (tmp_path / "trunc.hfrec").write_bytes(data[:-5])
    with pytest.raises(rec.RecordingError, match="truncated"):
        rec.read(tmp_path / "trunc.hfrec")
    (tmp_path / "magic.hfrec").write_bytes(b"XXXXXXXX" + data[8:])
    with pytest.raises(rec.RecordingError):
        rec.read(tmp_path / "magic.hfrec")
    with pytest.raises(rec.RecordingError):
        rec.record_dtype(9)


# ---- counter model --------------------------------------------------------------------------------------------

def test_counter_conversion_and_calibration_check() -> None:
    r = qemu.ticks_per_instruction(10, 25_000_000)
    assert r == pytest.approx(25.6)
    ctr = qemu.make_counter(qemu.COUNTER_ICOUNT, 25_000_000, 231, 25831, 51430, 10)
    assert ctr.count(231) == 1
    assert ctr.count(231 + round(1000 * 25.6)) == 1001
    # a calibration that does not match the stated shift is refused, not silently rescaled
    with pytest.raises(qemu.QemuError, match="calibration"):
        qemu.make_counter(qemu.COUNTER_ICOUNT, 25_000_000, 29, 3229, 6428, 10)


# ---- link checks ----------------------------------------------------------------------------------------------

def test_symcheck_rejects_heap_stdio_and_double(tmp_path: Path) -> None:
    need("arm-none-eabi-gcc")
    src = tmp_path / "bad.c"
    src.write_text("#include <stdlib.h>\n#include <stdio.h>\n"
                   "double g(double x) { return x * 2.5; }\n"
                   "float h(float x) { void *p = malloc(4); printf(\"%p\", p); free(p); return (float)g(x); }\n")
    obj = tmp_path / "bad.o"
    subprocess.run(["arm-none-eabi-gcc", *ARM, "-c", str(src), "-o", str(obj)], check=True)
    r = symcheck.check(obj)
    assert set(r["forbidden"]) == {"heap", "stdio", "double"}
    assert "malloc" in r["forbidden"]["heap"] and "__aeabi_dmul" in r["forbidden"]["double"]
    # with a double-precision FPU the arithmetic is an instruction, found by the disassembly check
    obj2 = tmp_path / "dp.o"
    subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard", "-mthumb", "-O2",
                    "-c", str(src), "-o", str(obj2)], check=True)
    r2 = symcheck.check(obj2)
    assert any("vmul.f64" in h for h in r2["f64"])  # type: ignore[union-attr]
    good = tmp_path / "good.c"
    good.write_text("float k(float x) { return x * 2.5f; }\n")
    subprocess.run(["arm-none-eabi-gcc", *ARM, "-c", str(good), "-o", str(tmp_path / "good.o")], check=True)
    r3 = symcheck.check(tmp_path / "good.o")
    assert not r3["forbidden"] and not r3["f64"] and not r3["fused"]
    # an inexact float libm call and a fused multiply-add (the target's bits would differ from the host's)
    fl = tmp_path / "fl.c"
    fl.write_text("#include <math.h>\nfloat s(float x) { return sinf(x) + sqrtf(x); }\n"
                  "float f(float a, float b, float c) { return fmaf(a, b, c); }\n")
    subprocess.run(["arm-none-eabi-gcc", *ARM, "-c", str(fl), "-o", str(tmp_path / "fl.o")], check=True)
    r4 = symcheck.check(tmp_path / "fl.o")
    assert r4["forbidden"] == {"libm-float": ["sinf"]}
    assert any("vfma.f32" in h for h in r4["fused"])  # type: ignore[union-attr]


# ---- stack analysis -------------------------------------------------------------------------------------------

def _ci(path: Path, nodes: dict[str, int], edges: list[tuple[str, str]]) -> None:
    lines = [f'graph: {{ title: "{path.stem}.c"']
    for n, b in nodes.items():
        lines.append(f'node: {{ title: "{n}" label: "{n}\\n{path.stem}.c:1:1\\n{b} bytes (static)" }}')
    for s, t in edges:
        lines.append(f'edge: {{ sourcename: "{s}" targetname: "{t}" label: "{path.stem}.c:2:2" }}')
    lines.append("}")
    path.write_text("\n".join(lines) + "\n")


def test_stack_worst_path_and_recursion(tmp_path: Path) -> None:
    _ci(tmp_path / "a.ci", {"root": 100, "a.c:helper": 40}, [("root", "leaf1"), ("root", "a.c:helper"),
                                                            ("a.c:helper", "leaf2")])
    _ci(tmp_path / "b.ci", {"leaf1": 300, "leaf2": 500}, [])
    res = stack.worst(stack.parse_ci(sorted(tmp_path.glob("*.ci"))), "root")
    assert res.bytes == 100 + 40 + 500 and not res.problems
    assert [p[0] for p in res.path] == ["root", "a.c:helper", "leaf2"]
    _ci(tmp_path / "b.ci", {"leaf1": 300, "leaf2": 500}, [("leaf2", "root")])
    res = stack.worst(stack.parse_ci(sorted(tmp_path.glob("*.ci"))), "root")
    assert any("recursion" in p for p in res.problems)
    _ci(tmp_path / "b.ci", {"leaf1": 300}, [])
    res = stack.worst(stack.parse_ci(sorted(tmp_path.glob("*.ci"))), "root")
    assert any("unknown" in p for p in res.problems)


# ---- end to end: the real step on the Cortex-M4F in QEMU --------------------------------------------------------

def test_replay_matches_host_float32(tmp_path: Path, core_f) -> None:
    need("qemu-system-arm")
    elf = REPO / "build" / "cross" / "cm4f" / "replay.elf"
    if not elf.exists():
        pytest.fail(f"{elf.relative_to(REPO)} is not built: `make test-py` builds it (mk/py.mk), or "
                    f"`make {elf.relative_to(REPO)}`")
    import replay

    path = tmp_path / "loop.hfrec"
    with rec.Recorder(path, 4, ctrl_cfg=cfgmod.load()) as r:
        _, outs = closed_loop(core_f, 60, r)
    recording = rec.read(path)
    tgt = replay.run_target(elf, "mps2-an386", 10, path, timeout_s=120)
    host = replay.run_host(recording)
    assert len(tgt.step) == 60
    np.testing.assert_array_equal(tgt.status, [o[0] for o in outs])
    np.testing.assert_array_equal(tgt.alloc_iter, host["alloc_iter"])
    tol = replay.Tolerance(1e-4, {"f_cmd_N": 6.5, "alpha_cmd_rad": 1e-4 * math.pi, "tau_c": 150.0,
                                  "d_hat": 150.0, "chi": 1e-5, "s_v": 1e-5})
    c = replay.conformance(tgt, host, tol)
    assert c["failed_steps"] == 0, c
    # the counts are exact and repeatable: a second run gives the same instructions on every step
    tgt2 = replay.run_target(elf, "mps2-an386", 10, path, timeout_s=120)
    np.testing.assert_array_equal(tgt.step, tgt2.step)
    assert tgt.step.min() > 1000 and tgt.stack.max() > 0
    # the step with a failed thruster is accepted and the phases add up to less than the whole step
    total_phases = sum(tgt.phases[p] for p in replay.PHASES)
    assert np.all(total_phases > 0)
    assert np.all(total_phases < tgt.step)
