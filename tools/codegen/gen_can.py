#!/usr/bin/env python3
"""Generate the node's CAN codec from the DBC file (run by the build; nothing generated is committed).

    gen_can.py firmware/node/holdfast.dbc OUTDIR

writes OUTDIR/holdfast_can.h and OUTDIR/holdfast_can.c with ``cantools generate_c_source`` (float32 scaling,
rounding on encode), so the C codec and the Python side (cantools loading the same DBC) cannot drift apart.

One post-processing step: cantools' encode helper for unsigned signals takes a ``double``, which on a Cortex-M4F
(single-precision FPU) pulls libgcc's soft-double routines into the firmware. It is replaced by the same helper in
float32 (renamed cantools_unsigned_from_float) returning ``uint32_t`` (every unsigned signal in the DBC is at most
16 bits wide, and every caller passes a rounded float). The replacement is exact-text: a cantools version that
changes the helper fails the build here instead of silently shipping double arithmetic.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

DOUBLE_HELPER = """static uint64_t cantools_unsigned_from_double(double value)
{
    if (value < 0) {
        return 0;
    }

    return (uint64_t)value;
}"""

FLOAT_HELPER = """static uint32_t cantools_unsigned_from_float(float value)
{
    /* holdfast: float32 replacement of the cantools encode helper (tools/codegen/gen_can.py) */
    if (value < 0.0f) {
        return 0u;
    }

    return (uint32_t)value;
}"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dbc", type=Path)
    ap.add_argument("outdir", type=Path)
    args = ap.parse_args()
    args.outdir.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "cantools", "generate_c_source", "--database-name", "holdfast_can",
           "--use-float", "--use-round", "-o", str(args.outdir), str(args.dbc)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    for name in ("holdfast_can.h", "holdfast_can.c"):
        if not (args.outdir / name).is_file():
            print(f"gen_can: cantools did not write {name}", file=sys.stderr)
            return 1
    src = args.outdir / "holdfast_can.c"
    text = src.read_text()
    if DOUBLE_HELPER not in text:
        print("gen_can: cantools' unsigned encode helper changed; update the float32 replacement", file=sys.stderr)
        return 1
    text = text.replace(DOUBLE_HELPER, FLOAT_HELPER).replace("cantools_unsigned_from_double(",
                                                             "cantools_unsigned_from_float(")
    if re.search(r"\bdouble\b", text):
        print("gen_can: generated codec still contains double arithmetic", file=sys.stderr)
        return 1
    src.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
