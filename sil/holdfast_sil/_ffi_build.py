"""Build the cffi (API mode) extension modules over the firmware's public headers.

    python -m holdfast_sil._ffi_build [--variant double|float|all]

Two modules are built, from the same C sources the firmware uses (no re-implementation in Python):
``holdfast_sil._hf_core_d`` (double, the host reference build) and ``holdfast_sil._hf_core_f`` (float32, the
target's arithmetic). When the node exists, ``holdfast_sil._hf_node_d`` / ``_hf_node_f`` add the DP node
(firmware/node/) with its build-time generated CAN and MAVLink codecs on top of the core.
The cdef is the preprocessed public header ``dp_ctrl.h``, so it can never drift from it.
The generated default configuration (tools/gen_config.py) is compiled in.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import cffi

PKG = Path(__file__).resolve().parent
REPO = PKG.parents[1]
CORE = REPO / "firmware" / "core"
BUILD = Path(os.environ.get("HOLDFAST_BUILD", REPO / "build"))
GEN_CFG = BUILD / "gen" / "dp_default_cfg.c"

#: public headers exposed to Python, in include order (dp_math.h: the vector tests call the helpers directly)
HEADERS = ["dp_ctrl.h", "dp_math.h"]
#: extra cdef text appended by other layers (e.g. the node) via extra_modules()
CDEF_EXTRA = """
"""


def preprocess(header: Path, defines: list[str], include_dirs: list[Path]) -> str:
    """Run the C preprocessor over header with empty stand-ins for libc headers (cffi knows those types)."""
    with tempfile.TemporaryDirectory() as fake:
        for name in ("stdint.h", "stddef.h", "math.h", "stdbool.h", "string.h"):
            Path(fake, name).write_text("")
        cmd = ["cc", "-E", "-P", "-nostdinc", f"-I{fake}"] + [f"-I{d}" for d in include_dirs] + defines
        cmd.append(str(header))
        return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def preprocess_headers(headers: list[str], defines: list[str], include_dirs: list[Path]) -> str:
    """Preprocess several headers as one translation unit (include guards drop the shared declarations)."""
    with tempfile.TemporaryDirectory() as tmp:
        wrapper = Path(tmp, "hf_cdef.h")
        wrapper.write_text("".join(f'#include "{h}"\n' for h in headers))
        return preprocess(wrapper, defines, include_dirs)


def ensure_gen_cfg() -> None:
    if not GEN_CFG.exists():
        subprocess.run([sys.executable, str(REPO / "tools" / "gen_config.py"), str(REPO / "config" / "holdfast.toml"),
                        "--c", str(GEN_CFG)], check=True)


def install(so: Path) -> Path:
    """Copy a built module into the package atomically (write + rename): a process that has the old module
    mapped keeps its inode, a new import sees the complete new file."""
    target = PKG / so.name
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    tmp.write_bytes(so.read_bytes())
    os.replace(tmp, target)
    return target


def build(variant: str) -> Path:
    double = variant == "double"
    name = "_hf_core_d" if double else "_hf_core_f"
    defines = ["-DDP_REAL_DOUBLE=1"] if double else ["-DDP_REAL_DOUBLE=0"]
    ensure_gen_cfg()
    ffi = cffi.FFI()
    cdef = preprocess_headers(HEADERS, defines, [CORE])
    ffi.cdef(cdef + CDEF_EXTRA)
    sources = sorted(str(p) for p in CORE.glob("*.c")) + [str(GEN_CFG)]
    ffi.set_source(
        f"holdfast_sil.{name}",
        "".join(f'#include "{h}"\n' for h in HEADERS),
        sources=sources,
        include_dirs=[str(CORE)],
        define_macros=[("DP_REAL_DOUBLE", "1" if double else "0")],
        extra_compile_args=["-std=c99", "-O2", "-Wall", "-Wextra", "-Wno-unused-parameter"],
        libraries=["m"],
    )
    tmp = BUILD / "cffi" / variant
    tmp.mkdir(parents=True, exist_ok=True)
    so = Path(ffi.compile(tmpdir=str(tmp), verbose=False))
    return install(so)


# ---- the DP node (firmware/node/): a third pair of modules, _hf_node_d / _hf_node_f ----------------------------
NODE = REPO / "firmware" / "node"
GEN_CAN = BUILD / "gen" / "can"
GEN_MAV = BUILD / "gen" / "mavlink"
#: node headers in the cdef, in include order (those present); dp_node_nmea.h: nav samples and the NMEA parser
NODE_HEADERS = ["dp_node.h", "dp_nmea.h", "dp_node_nmea.h"]
#: node API helpers exposed beyond dp_node.h (sizes the tests need)
NODE_CDEF_EXTRA = """
#define DP_NODE_CAN_TXQ_LEN ...
#define DP_NODE_MAV_TXBUF_LEN ...
#define DP_NODE_PARAM_NAME_LEN ...
#define DP_NODE_SIGN_KEY_LEN ...
#define DP_NMEA_HAVE_POS ...
#define DP_NMEA_HAVE_HDG ...
#define DP_NMEA_HAVE_VEL ...
#define DP_NMEA_HAVE_TIME ...
#define DP_NODE_NAV_POS ...
#define DP_NODE_NAV_HDG ...
#define DP_NODE_NAV_VEL ...
#define DP_NODE_NAV_RATE ...
"""


def ensure_node_gen(factors: list[float] | None = None) -> Path:
    """Generate the CAN codec (cantools, from holdfast.dbc, or the vessel's DBC for thrust factors other than the
    shipped ones: holdfast_sil.dbc) and the MAVLink C library (mavgen) if missing/stale. Returns the codec's
    directory."""
    from holdfast_sil import dbc as dbcmod
    if factors is None or dbcmod.is_default(factors):
        dbc, gen_can = NODE / "holdfast.dbc", GEN_CAN
    else:
        dbc, gen_can = dbcmod.dbc_path(factors, BUILD), BUILD / "gen" / f"can-{dbcmod.signature(factors)}"
    can_h = gen_can / "holdfast_can.h"
    if not can_h.exists() or can_h.stat().st_mtime < dbc.stat().st_mtime:
        subprocess.run([sys.executable, str(REPO / "tools" / "codegen" / "gen_can.py"), str(dbc), str(gen_can)],
                       check=True)
    if not (GEN_MAV / "common" / "mavlink.h").exists():
        subprocess.run([sys.executable, str(REPO / "tools" / "codegen" / "gen_mavlink.py"), str(GEN_MAV)],
                       check=True, stdout=subprocess.DEVNULL)
    return gen_can


def node_module_name(variant: str, factors: list[float] | None = None) -> str:
    """_hf_node_d / _hf_node_f, with the DBC's signature appended for a vessel's own thrust scaling."""
    from holdfast_sil import dbc as dbcmod
    base = "_hf_node_d" if variant == "double" else "_hf_node_f"
    return base if factors is None or dbcmod.is_default(factors) else f"{base}_{dbcmod.signature(factors)}"


def build_node(variant: str, factors: list[float] | None = None) -> Path:
    """The node with the core and the generated codecs; cdef = the preprocessed NODE_HEADERS (dp_node.h includes
    dp_ctrl.h). factors: thrust scaling of a vessel's DBC (holdfast_sil.dbc; None: the shipped DBC)."""
    double = variant == "double"
    name = node_module_name(variant, factors)
    defines = ["-DDP_REAL_DOUBLE=1"] if double else ["-DDP_REAL_DOUBLE=0"]
    ensure_gen_cfg()
    gen_can = ensure_node_gen(factors)
    ffi = cffi.FFI()
    headers = [h for h in NODE_HEADERS if (NODE / h).exists()]
    ffi.cdef(preprocess_headers(headers, defines, [NODE, CORE]) + NODE_CDEF_EXTRA)
    sources = (sorted(str(p) for p in CORE.glob("*.c")) + [str(GEN_CFG)]
               + sorted(str(p) for p in NODE.glob("*.c")))
    ffi.set_source(
        f"holdfast_sil.{name}",
        "".join(f'#include "{h}"\n' for h in headers),
        sources=sources,
        include_dirs=[str(NODE), str(CORE), str(gen_can)],
        define_macros=[("DP_REAL_DOUBLE", "1" if double else "0")],
        extra_compile_args=["-std=c99", "-O2", "-Wall", "-Wextra", "-Wno-unused-parameter",
                            "-isystem", str(GEN_MAV)],
        libraries=["m"],
    )
    tmp = BUILD / "cffi" / f"node-{variant}" / name
    tmp.mkdir(parents=True, exist_ok=True)
    so = Path(ffi.compile(tmpdir=str(tmp), verbose=False))
    return install(so)


# ---- the SIL's plant in C (sil/csrc/hf_plant.c): the world, not the firmware; one module, double only --------
CSRC = PKG.parent / "csrc"


def build_plant() -> Path:
    """``holdfast_sil._hf_plant``: hull, environment look-up and thrusters of sim.py's loop in C (hf_plant.h)."""
    ffi = cffi.FFI()
    ffi.cdef(preprocess(CSRC / "hf_plant.h", [], [CSRC])
             + "#define HF_PLANT_MAX_THR ...\n#define HF_PLANT_MAX_FAULTS ...\n#define HF_ERR_GRID ...\n")
    ffi.set_source(
        "holdfast_sil._hf_plant",
        '#include "hf_plant.h"\n',
        sources=[str(CSRC / "hf_plant.c")],
        include_dirs=[str(CSRC)],
        extra_compile_args=["-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-D_GNU_SOURCE", "-Wall",
                            "-Wextra"],
        libraries=["m"],
    )
    tmp = BUILD / "cffi" / "plant"
    tmp.mkdir(parents=True, exist_ok=True)
    so = Path(ffi.compile(tmpdir=str(tmp), verbose=False))
    return install(so)


def main() -> int:
    ap = argparse.ArgumentParser(description="build holdfast cffi modules")
    ap.add_argument("--variant", choices=["double", "float", "all"], default="all")
    ap.add_argument("--vessels", action="store_true",
                    help="also the double node of every vessel file (config/vessels/) whose thrust scaling needs "
                         "its own DBC (holdfast_sil.dbc)")
    args = ap.parse_args()
    for v in (["double", "float"] if args.variant == "all" else [args.variant]):
        print(f"built {build(v)}")
        if (NODE / "dp_node.h").exists():
            print(f"built {build_node(v)}")
    if args.vessels and (NODE / "dp_node.h").exists():
        from holdfast_sil import config as cfgmod
        from holdfast_sil import dbc as dbcmod
        done = set()
        for path in sorted((REPO / "config" / "vessels").glob("*.toml")):
            factors = dbcmod.thrust_factors(cfgmod.load(path))
            if not dbcmod.is_default(factors) and dbcmod.signature(factors) not in done:
                done.add(dbcmod.signature(factors))
                print(f"built {build_node('double', factors)} ({path.name})")
    print(f"built {build_plant()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
