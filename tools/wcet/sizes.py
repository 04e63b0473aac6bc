#!/usr/bin/env python3
"""Memory of the cross build: text/data/bss per module, what the linked image keeps, state-struct sizes.

    sizes.py --cross-dir build/cross [--out sizes.json]

Three views per target:
  objects  ``size`` of every object of libholdfast_core.a (and libholdfast_node.a): all functions, before the
           linker drops unused sections
  image    from the replay image's link map (--gc-sections): the bytes each module really contributes, own code
           and the libm/libc/libgcc members the step pulls in; "core flash" is their flash sum (the replay
           harness, the semihosting layer and the vector table are not counted)
  structs  sizeof of every state and interface struct of the target build (firmware/port/cortex-m/dp_sizes.c)
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

PREFIX = "arm-none-eabi-"
LIBS = {"libm.a": "libm", "libc_nano.a": "libc", "libc.a": "libc", "libgcc.a": "libgcc"}


def object_sizes(lib: Path) -> dict[str, dict[str, int]]:
    out = subprocess.run([PREFIX + "size", str(lib)], capture_output=True, text=True, check=True).stdout
    res = {}
    for line in out.splitlines()[1:]:
        p = line.split()
        if len(p) >= 6:
            name = p[5].removesuffix(".o")
            res[name] = {"text": int(p[0]), "data": int(p[1]), "bss": int(p[2])}
    return res


def module_of(path: str) -> str:
    m = re.search(r"([^/]+\.a)\(([^)]+)\)$", path)
    if m:
        lib, member = m.groups()
        if lib in LIBS:
            return LIBS[lib]
        return member.removesuffix(".o")
    return "port:" + Path(path).stem


def map_sizes(map_path: Path) -> dict[str, dict[str, int]]:
    """Per module: flash (text+rodata+data load) and RAM (data+bss) bytes kept in the image."""
    text = map_path.read_text()
    start = text.find("Linker script and memory map")
    lines = text[start:].splitlines()
    res: dict[str, dict[str, int]] = {}
    out_sec = ""
    pending: str | None = None
    for line in lines:
        m = re.match(r"^(\.[\w.]+)\s", line)
        if m:
            out_sec = m.group(1)
        m = re.match(r"^ (\.[\w.$]+)\s*$", line)
        if m:
            pending = m.group(1)
            continue
        m = re.match(r"^ (\.[\w.$]+)?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S+)$", line)
        if m and (m.group(1) or pending):
            size = int(m.group(3), 16)
            pending = None
            if size == 0 or out_sec not in (".text", ".data", ".bss", ".isr_vector", ".ARM.exidx"):
                continue
            mod = module_of(m.group(4))
            d = res.setdefault(mod, {"flash": 0, "ram": 0})
            if out_sec in (".text", ".isr_vector", ".ARM.exidx"):
                d["flash"] += size
            elif out_sec == ".data":
                d["flash"] += size
                d["ram"] += size
            else:
                d["ram"] += size
        else:
            pending = None if not line.startswith(" .") else pending
    return res


def struct_sizes(obj: Path) -> dict[str, int]:
    out = subprocess.run([PREFIX + "nm", "-S", str(obj)], capture_output=True, text=True, check=True).stdout
    res = {}
    for line in out.splitlines():
        p = line.split()
        if len(p) == 4 and p[3].startswith("dp_sizeof_"):
            res[p[3].removeprefix("dp_sizeof_")] = int(p[1], 16)
    return res


def collect(cross_dir: Path) -> dict[str, Any]:
    res: dict[str, Any] = {}
    for t in sorted(p.name for p in cross_dir.iterdir() if (p / "libholdfast_core.a").exists()):
        d = cross_dir / t
        objs = object_sizes(d / "libholdfast_core.a")
        if (d / "libholdfast_node.a").exists():
            objs.update({f"node:{k}": v for k, v in object_sizes(d / "libholdfast_node.a").items()})
        for need in (d / "replay.map", d / "port" / "dp_sizes.o"):
            if not need.exists():  # a missing file would read as 0 bytes, under every budget
                raise FileNotFoundError(f"{need} is missing: run make cross first")
        image = map_sizes(d / "replay.map")
        if not image:
            raise ValueError(f"{d / 'replay.map'}: no input section found (has the map format changed?)")
        core_mods = {k: v for k, v in image.items() if not k.startswith("port:")}
        res[t] = {
            "objects": objs,
            "objects_total": {k: sum(o[k] for o in objs.values()) for k in ("text", "data", "bss")},
            "image": image,
            "core_flash_bytes": sum(v["flash"] for v in core_mods.values()),
            "core_flash_own_bytes": sum(v["flash"] for k, v in core_mods.items() if k not in LIBS.values()),
            "core_flash_lib_bytes": sum(v["flash"] for k, v in core_mods.items() if k in LIBS.values()),
            "core_static_ram_bytes": sum(v["ram"] for v in core_mods.values()),
            "structs": struct_sizes(d / "port" / "dp_sizes.o"),
        }
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cross-dir", type=Path, required=True)
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    res = collect(a.cross_dir)
    for t, r in res.items():
        print(f"[{t}] core flash in the image: {r['core_flash_bytes']} bytes (own {r['core_flash_own_bytes']}, "
              f"libm/libc/libgcc {r['core_flash_lib_bytes']}); static RAM {r['core_static_ram_bytes']} bytes")
        for name, v in sorted(r["objects"].items()):
            print(f"  {name:16s} text {v['text']:6d} data {v['data']:5d} bss {v['bss']:5d}")
        print("  structs: " + ", ".join(f"{k} {v}" for k, v in sorted(r["structs"].items())))
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
