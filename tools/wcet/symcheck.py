#!/usr/bin/env python3
"""Link checks of the cross build: no heap, no stdio, no double-precision arithmetic in the firmware.

    symcheck.py FILE... [--json OUT]

FILE is a static library or object (its undefined references are what it would pull in, its definitions what
it brings) or a linked image (everything that was linked). Two independent checks per file:

  symbols      no malloc/free family or sbrk (heap), no printf/puts family (stdio), no double-precision
               soft-float helper (__aeabi_dadd, __aeabi_f2d, __adddf3, ...), no double libm entry (sin, pow, ...),
               no float libm entry that IEEE 754 does not round exactly (sinf, powf, atan2f, ... and newlib's
               __ieee754_/__kernel_ internals): the float build uses the core's own dp_sinf, dp_powf, ...
               (firmware/core/dp_mathf.h), which give the host's bits; sqrtf, fabsf, floorf, fmodf are exact
  disassembly  no instruction that operates on double precision (any ``.f64`` form: the single-precision FPUs
               of the M4F and the M7 targets have none, so the assembler could only emit them for an FPU we do
               not target, but the check does not rely on that), and no fused multiply-add (vfma, vfms, vfnma,
               vfnms): one rounding instead of two would part the target's results from the host's

Exit status 1 with the list of offenders if anything is found. ``--selftest`` is not needed: the Python tests
build an object that uses malloc, printf and a double and check that this script rejects it.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
from pathlib import Path

PREFIX = os.environ.get("CROSS_PREFIX", "arm-none-eabi-")

FORBIDDEN = {
    "heap": re.compile(r"^_?(malloc|calloc|realloc|free|memalign|aligned_alloc|posix_memalign|valloc|pvalloc|"
                       r"sbrk|_sbrk|_sbrk_r|_malloc_r|_free_r|_calloc_r|_realloc_r|__malloc_lock|_malloc_trim_r)$"),
    "stdio": re.compile(r"^_?(printf|fprintf|sprintf|snprintf|vprintf|vfprintf|vsprintf|vsnprintf|iprintf|"
                        r"fiprintf|siprintf|puts|fputs|putchar|fputc|fwrite|_printf_r|_vfprintf_r|_svfprintf_r|"
                        r"_vfiprintf_r|__sfvwrite_r|_puts_r|__swsetup_r)$"),
    "double": re.compile(r"^(__aeabi_(dadd|dsub|drsub|dmul|ddiv|dneg|dcmp\w+|cdcmp\w+|cdrcmp\w+|d2f|f2d|d2iz|"
                         r"d2uiz|d2lz|d2ulz|i2d|ui2d|l2d|ul2d)|__(add|sub|mul|div|neg)df3|__extendsfdf2|"
                         r"__truncdfsf2|__float(un)?(si|di)df|__fix(uns)?df(si|di)|__(eq|ne|lt|le|gt|ge|unord)df2)$"),
    "double-libm": re.compile(r"^(__ieee754_)?(sin|cos|tan|asin|acos|atan|atan2|sqrt|pow|exp|exp2|log|log2|"
                              r"log10|floor|ceil|fmod|fabs|hypot|round|trunc|sinh|cosh|tanh|cbrt|frexp|ldexp|"
                              r"scalbn|copysign|modf|nearbyint|rint)$"),
    "libm-float": re.compile(r"^(__ieee754_|__kernel_)?(sin|cos|tan|asin|acos|atan|atan2|pow|exp|exp2|expm1|log|"
                             r"log2|log10|log1p|hypot|sinh|cosh|tanh|cbrt|sincos|rem_pio2)f$"),
}
F64 = re.compile(r"\.f64\b|\.f32\.f64\b|\.f64\.")
FUSED = re.compile(r"^vfn?m[as]\b")


def tool(name: str) -> str:
    return PREFIX + name


def symbols(path: Path) -> tuple[set[str], set[str]]:
    """(undefined, defined) symbol names of an archive, object or image."""
    out = subprocess.run([tool("nm"), "-A", str(path)], capture_output=True, text=True, check=True).stdout
    undef: set[str] = set()
    defined: set[str] = set()
    for line in out.splitlines():
        toks = line.split()
        if len(toks) >= 2 and toks[-2] == "U":
            undef.add(toks[-1])
        elif len(toks) >= 3 and toks[-2] in "TtDdBbRrWwVvCc" and len(toks[-2]) == 1:
            defined.add(toks[-1])
    # an archive's undefined references that another member defines are internal, not pulled from outside
    return undef - defined, defined


def f64_instructions(path: Path, rx: re.Pattern[str] = F64) -> list[str]:
    """Disassembled instructions whose mnemonic matches rx (default: those operating on double precision), as
    'function: instruction' strings."""
    out = subprocess.run([tool("objdump"), "-d", "--no-show-raw-insn", str(path)], capture_output=True, text=True,
                         check=True).stdout
    hits = []
    func = "?"
    for line in out.splitlines():
        m = re.match(r"^[0-9a-f]+ <([^>]+)>:", line)
        if m:
            func = m.group(1)
            continue
        if ":\t" in line:
            insn = line.split(":\t", 1)[1].strip()
            mnemonic = insn.split(None, 1)[0] if insn else ""
            if rx.search(mnemonic):
                hits.append(f"{func}: {insn}")
    return hits


def check(path: Path) -> dict[str, object]:
    undef, defined = symbols(path)
    image = path.suffix == ".elf"
    # an image: everything linked; a library: what it brings and what it would pull in
    names = defined if image else (undef | defined)
    found = {cat: sorted(n for n in names if rx.match(n)) for cat, rx in FORBIDDEN.items()}
    found = {k: v for k, v in found.items() if v}
    f64 = f64_instructions(path)
    fused = f64_instructions(path, FUSED)
    return {"file": str(path), "kind": "image" if image else "library", "forbidden": found, "f64": f64,
            "fused": fused, "external": sorted(undef) if not image else [], "n_defined": len(defined)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", type=Path)
    ap.add_argument("--json", type=Path, help="write the findings here")
    a = ap.parse_args()
    results = [check(p) for p in a.files]
    bad = 0
    for r in results:
        fb = r["forbidden"]
        f64 = r["f64"]
        fused = r["fused"]
        assert isinstance(fb, dict) and isinstance(f64, list) and isinstance(fused, list)
        status = "ok" if not fb and not f64 and not fused else "FORBIDDEN"
        ext = r["external"]
        extra = f"; pulls in: {' '.join(ext)}" if ext else ""  # type: ignore[arg-type]
        print(f"symcheck {status}: {r['file']} ({r['kind']}, {r['n_defined']} symbols){extra}")
        for cat, names in fb.items():
            print(f"  {cat}: {' '.join(names)}")
        for h in f64[:20]:
            print(f"  double-precision instruction: {h}")
        for h in fused[:20]:
            print(f"  fused multiply-add: {h}")
        bad += bool(fb or f64 or fused)
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(results, indent=1))
    print(f"symcheck: {len(results)} files checked, {bad} with heap/stdio/double-precision/inexact-libm/fused code")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
