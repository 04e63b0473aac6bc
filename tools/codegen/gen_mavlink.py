#!/usr/bin/env python3
"""Generate the MAVLink 2 C headers from the dialect XML shipped with the pinned pymavlink (run by the build).

    gen_mavlink.py OUTDIR [--dialect common]

writes OUTDIR/<dialect>/mavlink.h and the protocol helpers (framing, CRC, signing with SHA-256) with mavgen.
The XML is taken from the installed pymavlink wheel (sil/requirements.txt pins its version), so the C node and
pymavlink on the Python side speak exactly the same message set.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("outdir", type=Path)
    ap.add_argument("--dialect", default="common")
    args = ap.parse_args()

    import pymavlink
    from pymavlink.generator import mavgen

    xml = Path(pymavlink.__file__).resolve().parent / "dialects" / "v20" / f"{args.dialect}.xml"
    if not xml.is_file():
        print(f"gen_mavlink: {xml.name} not found in pymavlink", file=sys.stderr)
        return 1
    opts = mavgen.Opts(str(args.outdir), wire_protocol=mavgen.mavparse.PROTOCOL_2_0, language="C",
                       validate=False, strict_units=False)
    if not mavgen.mavgen(opts, [str(xml)]):
        print("gen_mavlink: mavgen failed", file=sys.stderr)
        return 1
    header = args.outdir / args.dialect / "mavlink.h"
    if not header.is_file():
        print(f"gen_mavlink: {header} missing", file=sys.stderr)
        return 1
    (args.outdir / "PYMAVLINK_VERSION").write_text(_version() + "\n")
    return 0


def _version() -> str:
    from importlib.metadata import version

    return version("pymavlink")


if __name__ == "__main__":
    raise SystemExit(main())
