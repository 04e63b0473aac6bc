#!/usr/bin/env python3
"""Worst-case stack of a function from GCC's call graph (-fcallgraph-info=su) plus the linked image.

    stack.py --ci-dir build/cross/cm4f --root dp_ctrl_step [--elf replay.elf] [--budget budget.toml] [--json OUT]

Own code: every ``.ci`` file under --ci-dir gives each function's frame (the ``-fstack-usage`` figure, which
GCC marks static, dynamic or dynamic,bounded) and its call edges. Library code (libm, libc, libgcc), which has no
``.ci`` file, is analysed from the linked image's disassembly: its frame is the prologue's pushes, vpushes and
stack-pointer subtractions, its edges its ``bl``/``b.w`` targets. The worst case is the deepest path from the
root. A recursive cycle, an indirect call or a dynamic frame makes the bound unknown and fails the check.

The measured high-water mark of the replay (tools/wcet/wcet.py) is the independent cross-check: it must not
exceed this static bound.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

PREFIX = "arm-none-eabi-"


@dataclass
class Func:
    name: str
    frame: int | None  # bytes; None: unknown
    qualifier: str
    source: str  # "ci" or "elf"
    calls: set[str] = field(default_factory=set)


NODE_RE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"(.*)\}')
EDGE_RE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
BYTES_RE = re.compile(r"\\n(\d+) bytes \(([^)]+)\)")


def parse_ci(files: list[Path]) -> dict[str, Func]:
    funcs: dict[str, Func] = {}
    for f in files:
        for line in f.read_text().splitlines():
            m = NODE_RE.match(line)
            if m:
                title, label, _ = m.groups()
                bm = BYTES_RE.search(label)
                if bm:  # a definition in this unit
                    funcs[title] = Func(title, int(bm.group(1)), bm.group(2), "ci")
                continue
            m = EDGE_RE.match(line)
            if m:
                src, tgt = m.groups()
                funcs.setdefault(src, Func(src, None, "unknown", "ci")).calls.add(tgt)
    return funcs


def parse_elf(elf: Path) -> dict[str, Func]:
    """Frame and callees of every function in the image, from its disassembly (prologue only)."""
    out = subprocess.run([PREFIX + "objdump", "-d", "--no-show-raw-insn", str(elf)], capture_output=True,
                         text=True, check=True).stdout
    funcs: dict[str, Func] = {}
    cur: Func | None = None
    in_prologue = False
    n_insn = 0
    for line in out.splitlines():
        m = re.match(r"^[0-9a-f]+ <([^>]+)>:", line)
        if m:
            cur = Func(m.group(1), 0, "static", "elf")
            funcs[cur.name] = cur
            in_prologue = True
            n_insn = 0
            continue
        if cur is None or ":\t" not in line:
            continue
        insn = line.split(":\t", 1)[1].strip()
        parts = insn.split(None, 1)
        if not parts:
            continue
        op, args = parts[0], (parts[1] if len(parts) > 1 else "")
        n_insn += 1
        assert cur.frame is not None
        if in_prologue:
            if op.startswith("push") or (op.startswith("stmdb") and args.startswith("sp!")):
                cur.frame += 4 * _reglist_len(args)
            elif op.startswith("vpush") or (op.startswith("vstmdb") and args.startswith("sp!")):
                cur.frame += _vreglist_bytes(args)
            elif re.match(r"subw?(\.w)?$", op) and re.match(r"sp, (sp, )?#\d+", args):
                cur.frame += int(args.rsplit("#", 1)[1].split()[0])
            elif op.startswith(("b", "cb", "pop", "ldm", "bx")) or n_insn > 16:
                in_prologue = False
        tm = re.search(r"<([^>+]+)>", args)
        if tm and (op.startswith("bl") or op in ("b.w", "b")) and tm.group(1) != cur.name:
            if op.startswith("bl"):
                cur.calls.add(tm.group(1))
            elif op == "b.w" or not tm.group(1).startswith(cur.name):
                cur.calls.add(tm.group(1))  # tail call: counted as a call (conservative)
        if op.startswith("blx") and not tm:
            cur.calls.add("__indirect_call")
    return funcs


def _reglist_len(args: str) -> int:
    body = args[args.find("{") + 1:args.find("}")]
    n = 0
    for part in body.split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-")
            n += int(b.strip().lstrip("r")) - int(a.strip().lstrip("r")) + 1
        elif part:
            n += 1
    return n


def _vreglist_bytes(args: str) -> int:
    body = args[args.find("{") + 1:args.find("}")]
    total = 0
    for part in body.split(","):
        part = part.strip()
        size = 8 if part.startswith("d") else 4
        if "-" in part:
            a, b = part.split("-")
            total += size * (int(b.strip()[1:]) - int(a.strip()[1:]) + 1)
        elif part:
            total += size
    return total


@dataclass
class Result:
    root: str
    bytes: int | None
    path: list[tuple[str, int | None, str]]
    problems: list[str]


def worst(funcs: dict[str, Func], root: str) -> Result:
    problems: list[str] = []
    memo: dict[str, tuple[int, list[str]]] = {}
    onpath: set[str] = set()

    def resolve(name: str, caller: str) -> str | None:
        if name in funcs:
            return name
        # a static function called from its own unit is titled "file:name"
        unit = caller.rsplit(":", 1)[0] if ":" in caller else ""
        if unit and f"{unit}:{name}" in funcs:
            return f"{unit}:{name}"
        return None

    def visit(name: str) -> tuple[int, list[str]]:
        if name in memo:
            return memo[name]
        if name in onpath:
            problems.append(f"recursion through {name}")
            return 0, [name]
        f = funcs[name]
        if f.frame is None:
            problems.append(f"no frame size for {name}")
        elif "dynamic" in f.qualifier:
            problems.append(f"{name}: {f.qualifier} stack frame")
        onpath.add(name)
        best = (0, [])
        for c in sorted(f.calls):
            if c == "__indirect_call":
                problems.append(f"indirect call in {name}")
                continue
            r = resolve(c, name)
            if r is None:
                problems.append(f"{name} calls {c}, whose stack is unknown (not in the call graph or the image)")
                continue
            d, p = visit(r)
            if d > best[0] or not best[1]:
                best = (d, p)
        onpath.discard(name)
        res = ((f.frame or 0) + best[0], [name, *best[1]])
        memo[name] = res
        return res

    if root not in funcs:
        return Result(root, None, [], [f"{root} not found"])
    total, path = visit(root)
    return Result(root, total, [(n, funcs[n].frame, funcs[n].source) for n in path], sorted(set(problems)))


def analyse(ci_dir: Path, root: str, elf: Path | None) -> Result:
    ci = sorted(p for p in ci_dir.rglob("*.ci") if "/port/" not in str(p))
    funcs = parse_elf(elf) if elf else {}
    # the image gives library functions; the call graph overrides it for our own code (its figures are GCC's)
    own = parse_ci(ci)
    for name, f in own.items():
        if f.frame is not None or name not in funcs:
            funcs[name] = f
    # a global in the .ci graph whose definition is in the image only (e.g. libm) keeps the image's figure
    return worst(funcs, root)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ci-dir", type=Path, required=True)
    ap.add_argument("--root", default="dp_ctrl_step")
    ap.add_argument("--elf", type=Path, help="linked image (for library functions); default: CI_DIR/replay.elf")
    ap.add_argument("--budget", type=Path)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    elf = a.elf or (a.ci_dir / "replay.elf")
    res = analyse(a.ci_dir, a.root, elf if elf.exists() else None)
    print(f"stack: worst case of {res.root}: {res.bytes} bytes (call graph + image)")
    for name, frame, src in res.path:
        print(f"  {frame if frame is not None else '?':>6} {name} [{src}]")
    for p in res.problems:
        print(f"  problem: {p}")
    limit = None
    if a.budget:
        limit = tomllib.loads(a.budget.read_text()).get("memory", {}).get("stack_bytes_max")
        if limit is None:
            print(f"stack: {a.budget} has no [memory] stack_bytes_max: nothing to check against")
            return 1
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({"root": res.root, "bytes": res.bytes, "path": res.path,
                                      "problems": res.problems, "budget": limit}, indent=1))
    if res.problems or res.bytes is None:
        return 1
    if limit is not None and res.bytes > limit:
        print(f"stack: {res.bytes} bytes exceeds the budget of {limit} bytes ({a.budget})")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
