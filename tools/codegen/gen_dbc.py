#!/usr/bin/env python3
"""Write the thruster protocol's DBC for a vessel file: firmware/node/holdfast.dbc with each thruster's thrust
signals scaled to its limits (the rule is in sil/holdfast_sil/dbc.py; docs/vessels.md).

    gen_dbc.py VESSEL.toml OUT.dbc

For the paper's ship (config/holdfast.toml) the output is the shipped DBC byte for byte.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "sil"))
from holdfast_sil import config, dbc  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", type=Path)
    ap.add_argument("out", type=Path)
    args = ap.parse_args()
    factors = dbc.thrust_factors(config.load(args.config))
    args.out.write_text(dbc.dbc_text(factors))
    print(f"gen_dbc: {args.out}: thrust factors (N per bit) " + ", ".join(f"{f:g}" for f in factors))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
