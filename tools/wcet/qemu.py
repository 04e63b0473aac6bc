#!/usr/bin/env python3
"""Run a Cortex-M image in QEMU with semihosting and instruction counting, and convert counter ticks.

    qemu.py --machine mps2-an386 --shift 10 IMAGE.elf [ARG ...]      run, pass the semihosting arguments
    qemu.py --machine mps2-an386 --shift 10 --selftest selftest.elf   check the counter against known counts

Counting (docs/wcet.md): under ``-icount shift=N,align=off,sleep=off`` QEMU advances virtual time by 2^N ns per
executed instruction, and SysTick on the mps2 machines runs at SYSCLK = 25 MHz, so one instruction is
R = 2^N * 25e6 / 1e9 ticks (25.6 at N = 10). A measured call costs

    instructions = round((T - T_empty) / R) + 1

where T_empty is the same measurement around a call to a routine of one instruction (``bx lr``). The image's
calibration (1000 and 2000 nops) must agree with R, or the run is refused: a wrong shift or clock would
otherwise scale every count silently.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

COUNTER_ICOUNT = 1
COUNTER_CYCLES = 2


class QemuError(RuntimeError):
    """QEMU failed, timed out, or the counter calibration does not match the stated model."""


@dataclass(frozen=True)
class Counter:
    """Conversion of raw counter ticks into instructions (QEMU) or cycles (DWT)."""

    kind: int
    hz: int
    empty: int
    ticks_per_unit: float

    def count(self, ticks: int) -> int:
        """Instructions (icount) or cycles (DWT) of one measured call, the measurement overhead removed."""
        if self.kind == COUNTER_ICOUNT:
            return round((ticks - self.empty) / self.ticks_per_unit) + 1
        return int(ticks - self.empty)

    @property
    def unit(self) -> str:
        return "instructions" if self.kind == COUNTER_ICOUNT else "cycles"


def ticks_per_instruction(shift: int, hz: int) -> float:
    """SysTick ticks per executed instruction under -icount shift (2^shift ns per instruction)."""
    return (2 ** shift) * hz / 1e9


def make_counter(kind: int, hz: int, empty: int, nop1000: int, nop2000: int, shift: int | None) -> Counter:
    """Counter from an image's calibration block; for icount, checks it against the shift's model."""
    if kind == COUNTER_ICOUNT:
        if shift is None:
            raise QemuError("an icount counter needs the -icount shift it ran with")
        r = ticks_per_instruction(shift, hz)
        measured = (nop2000 - nop1000) / 1000.0
        if abs(measured - r) > 0.002 * r:
            raise QemuError(f"counter calibration: {measured:.4f} ticks per instruction measured, {r:.4f} "
                            f"expected for shift {shift} at {hz} Hz (wrong shift, clock or no -icount?)")
        return Counter(kind, hz, empty, r)
    if kind == COUNTER_CYCLES:
        return Counter(kind, hz, empty, 1.0)
    raise QemuError(f"unknown counter kind {kind}")


def qemu_cmd(elf: Path, machine: str, shift: int, args: list[str]) -> list[str]:
    sh = "enable=on,target=native" + "".join(f",arg={a}" for a in [elf.stem, *args])
    return [os.environ.get("QEMU_ARM", "qemu-system-arm"), "-M", machine, "-nographic", "-monitor", "none",
            "-serial", "none", "-semihosting-config", sh, "-icount", f"shift={shift},align=off,sleep=off",
            "-kernel", str(elf)]


def run(elf: Path, machine: str, shift: int, args: list[str], timeout_s: float, cwd: Path | None = None) -> str:
    """Run the image to its semihosting exit; returns its console text; raises QemuError on a non-zero exit."""
    if any((" " in a) or ("," in a) for a in args):
        raise QemuError("semihosting arguments may not contain spaces or commas")
    cmd = qemu_cmd(elf.resolve(), machine, shift, args)
    try:
        p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout_s, check=False)
    except subprocess.TimeoutExpired as exc:
        raise QemuError(f"{elf.name}: QEMU did not finish within {timeout_s:.0f} s") from exc
    # semihosting console text arrives on QEMU's stderr (no chardev is given), with QEMU's own messages
    text = p.stdout + p.stderr
    if p.returncode != 0:
        raise QemuError(f"{elf.name} on {machine} exited with {p.returncode}: {text.strip()}")
    return text


def selftest(text: str, shift: int, hz: int = 25_000_000) -> list[str]:
    """Check a selftest image's output: every CASE exact, repeated cases identical. Returns problem lines."""
    cal: dict[str, int] = {}
    cases: dict[str, list[tuple[int, int]]] = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0] == "CAL":
            cal[parts[1]] = int(parts[2])
        elif len(parts) == 4 and parts[0] == "CASE":
            cases.setdefault(parts[1], []).append((int(parts[2]), int(parts[3])))
    problems = []
    if set(cal) != {"empty", "nop1000", "nop2000"} or not cases:
        return ["selftest output incomplete:\n" + text]
    ctr = make_counter(COUNTER_ICOUNT, hz, cal["empty"], cal["nop1000"], cal["nop2000"], shift)
    for name, runs in cases.items():
        for ticks, expected in runs:
            got = ctr.count(ticks)
            status = "ok" if got == expected else "WRONG"
            print(f"  {name:8s} {got:6d} instructions (expected {expected}) {status}")
            if got != expected:
                problems.append(f"{name}: {got} instructions counted, {expected} by construction")
        # raw ticks may differ by one between repeats (the tick phase); the instruction count may not
        if len({ctr.count(t) for t, _ in runs}) != 1:
            problems.append(f"{name}: repeated measurements differ ({[t for t, _ in runs]} ticks)")
    return problems


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("elf", type=Path)
    ap.add_argument("args", nargs="*")
    ap.add_argument("--machine", default="mps2-an386")
    ap.add_argument("--shift", type=int, default=10)
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--selftest", action="store_true", help="check the counter against known instruction counts")
    a = ap.parse_args()
    try:
        text = run(a.elf, a.machine, a.shift, a.args, a.timeout)
    except QemuError as exc:
        print(f"qemu: {exc}", file=sys.stderr)
        return 1
    if not a.selftest:
        sys.stdout.write(text)
        return 0
    problems = selftest(text, a.shift)
    for p in problems:
        print(f"selftest: {p}", file=sys.stderr)
    n_cases = sum(1 for line in text.splitlines() if line.startswith("CASE"))
    print(f"selftest on {a.machine}, shift {a.shift}: {n_cases} measurements, {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
