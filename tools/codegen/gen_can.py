#!/usr/bin/env python3
"""Generate the node's CAN codec from the DBC file (run by the build; nothing generated is committed).

    gen_can.py firmware/node/holdfast.dbc OUTDIR

writes OUTDIR/holdfast_can.h and OUTDIR/holdfast_can.c with ``cantools generate_c_source`` (float32 scaling,
rounding on encode), so the C codec and the Python side (cantools loading the same DBC) cannot drift apart.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path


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
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
