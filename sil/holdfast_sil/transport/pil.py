"""``--transport pil``: processor-in-the-loop. The SIL world against the node's board image on an emulated Cortex-M4F.

QEMU (``qemu-system-arm -M mps2-an386``) runs ``build/cross/cm4f/pil.elf`` (firmware/port/cortex-m/board_main.c:
the node's main loop as a board runs it). Its three UARTs are host ptys (``-serial pty``):

=========  ==========================================  ===============================================
UART       carries                                     host side
=========  ==========================================  ===============================================
UART0      MAVLink 2 (nav in, telemetry, parameters,    raw bytes; the harness's nav sensor, operator and
           commands): the bytes holdfastd sends on UDP  any ``--gcs`` ground station share the line
UART1      the thruster CAN bus as SLCAN / LAWICEL      python-can's ``slcan`` interface: the SIL's
                                                        thruster drives run unchanged on it
UART2      the PIL sync line                            strobes out, per-tick reports in
=========  ==========================================  ===============================================

Lockstep (docs/pil.md): QEMU runs with ``-icount shift=N,align=off,sleep=off`` (guest time = instructions, exact
counts). Each period the world sends its feedback frames and nav, then the strobe ``T k mav_total can_total``
(cumulative bytes and frames sent so far); the board ticks once it has received exactly that much, and answers
``K k mav_tx_total can_tx_total ...``; the world then waits until it has read that many MAVLink bytes and CAN
frames. Nothing is timed: every wait is for a count, with a timeout that only catches a dead board.

``--gcs`` relays the board's MAVLink to the ground station and the station's bytes to the board, and runs the
board on its own clock (``tick="timer"``: the CMSDK timer, ``-icount ...,sleep=on``): the world follows the board's
reports in real time. ``tick="sync"`` with a ground station paces the lockstep to the wall clock instead.
"""

from __future__ import annotations

import os
import re
import select
import subprocess
import tempfile
import time
import tty
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can

from ..link import ControllerLink, LinkError, load_core
from .daemon import BUILD
from .faults import WirePlan
from .gcs import GroundStation
from .mavlink import DEFAULT_DATUM, MavCodec, MemoryLink
from .params import ordered, params_for
from .world import World, fresh_samples, run_node_params

PIL_ELF = Path(os.environ.get("HOLDFAST_PIL_ELF", BUILD / "cross" / "cm4f" / "pil.elf"))
PIL_SHIFT = int(os.environ.get("HOLDFAST_PIL_SHIFT", "7"))
MACHINE = "mps2-an386"
SYSCLK_HZ = 25_000_000  # SysTick clock of the mps2 machines

_K_FIELDS = ("k", "mav_tx", "can_tx", "cnt_rx", "cnt_tick", "cnt_tx", "status", "mode", "missed", "stack_hwm",
             "n_mav_rx", "n_can_rx", "n_lost", "n_refused")


@dataclass
class TickReport:
    """One line ``K ...`` of the board: a period's raw counter figures (SysTick counts) and totals."""

    k: int
    mav_tx: int
    can_tx: int
    cnt_rx: int
    cnt_tick: int
    cnt_tx: int
    status: int
    mode: int
    missed: int
    stack_hwm: int
    n_mav_rx: int
    n_can_rx: int
    n_lost: int
    n_refused: int


def board_params(ctrl_cfg: dict[str, Any]) -> dict[str, float]:
    """Node parameters that turn the board's built-in configuration into ctrl_cfg; LinkError for a difference
    no parameter expresses (the board, like holdfastd, runs config/holdfast.toml)."""
    from .. import config as cfgmod
    return params_for(ctrl_cfg, cfgmod.DEFAULT_CONFIG, "the board image")


#: absolute part of the metric tolerance (the relative part is the replay conformance's rtol, 1e-4,
#: tools/wcet/budget.toml [conformance]). Errors and their integrals: 1e-4 of the run's scale (1 m, 1 deg); forces:
#: 1e-4 of f_ref (65 kN, the conformance's tau_c_fs); settle time: one control period (it is a grid point).
METRIC_ATOL = {"settle_time_s": 0.1, "settle_time_axis_s": 0.1, "iae": 1e-4, "itse": 1e-4, "control_index": 1e-4,
               "control_index_alt": 1e-4, "steady_max_abs_err": 1e-4, "alloc_residual_mean": 6.5,
               "alloc_residual_max": 6.5, "chattering": 6.5}


def compare_metrics(ref: dict[str, Any], pil: dict[str, Any], rtol: float = 1e-4) -> list[dict[str, Any]]:
    """Every metric of metrics.from_result, PIL against the in-process run: |pil - ref| <= atol + rtol |ref|."""
    rows = []
    for key, atol in METRIC_ATOL.items():
        a, b = ref.get(key), pil.get(key)
        pairs = list(zip(a, b, strict=True)) if isinstance(a, list) and isinstance(b, list) else [(a, b)]
        for i, (h, t) in enumerate(pairs):
            name = f"{key}[{i}]" if isinstance(a, list) else key
            tol = atol + rtol * abs(float(h or 0.0))
            if h is None or t is None:
                ok, diff = (h is None and t is None), None
            else:
                diff = abs(float(t) - float(h))
                ok = diff <= tol
            rows.append({"metric": name, "host_float": h, "pil": t, "diff": diff, "tol": tol, "ok": bool(ok)})
    return rows


class _Pty:
    """The host end of one QEMU ``-serial pty``: raw, non-blocking."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self.fd)
        self._buf = bytearray()

    def write(self, data: bytes, timeout_s: float) -> None:
        view = memoryview(data)
        t_end = time.monotonic() + timeout_s
        while view:
            try:
                n = os.write(self.fd, view)
                view = view[n:]
            except BlockingIOError:
                if time.monotonic() > t_end:
                    raise LinkError(f"{self.path}: the board does not take its input") from None
                select.select([], [self.fd], [], 0.05)

    def read_available(self) -> bytes:
        chunks = []
        while True:
            try:
                data = os.read(self.fd, 65536)
            except BlockingIOError:
                break
            if not data:
                break
            chunks.append(data)
        return b"".join(chunks)

    def readline(self, timeout_s: float, alive: Callable[[], None]) -> str:
        t_end = time.monotonic() + timeout_s
        while b"\n" not in self._buf:
            rem = t_end - time.monotonic()
            if rem <= 0:
                raise LinkError(f"{self.path}: no line from the board within {timeout_s} s")
            if select.select([self.fd], [], [], min(rem, 0.5))[0]:
                try:
                    data = self.read_available()
                except OSError:  # EIO: QEMU closed its end
                    data = b""
                if not data:
                    alive()
                    time.sleep(0.05)  # readable but empty: the far end is going; alive() raises once it is gone
                self._buf += data
            else:
                alive()
        i = self._buf.index(b"\n")
        line = bytes(self._buf[:i]).decode(errors="replace")
        del self._buf[:i + 1]
        return line

    def close(self) -> None:
        os.close(self.fd)


class PilLink(ControllerLink):
    """The node's board image in QEMU, in lockstep with the world (or paced to real time with ``gcs``)."""

    def __init__(self, ctrl_cfg: dict[str, Any], n_thr: int, variant: str = "float", *,
                 elf: Path | str | None = None, shift: int | None = None, plan: WirePlan | None = None,
                 datum: tuple[float, float] = DEFAULT_DATUM, gcs: str | None = None, cmd_timeout_s: float = 0.5,
                 engage: bool = True, node_params: dict[str, float] | None = None,
                 f_max_N: Sequence[float] | None = None, handshake_timeout_s: float = 30.0,
                 engage_timeout_s: float = 20.0, step_setpoint: bool = True, tick: str | None = None,
                 realtime: bool = False) -> None:
        self.tick = tick if tick is not None else ("timer" if gcs else "sync")
        if self.tick not in ("sync", "timer"):
            raise LinkError(f"tick {self.tick!r}: expected 'sync' (lockstep) or 'timer' (the board's own clock)")
        self.core = load_core(variant)
        self.ffi = self.core.ffi
        self.n_thr = n_thr
        self.dt_s = float(ctrl_cfg["dt_s"])
        self.elf = Path(elf) if elf is not None else PIL_ELF
        self.shift = PIL_SHIFT if shift is None else shift
        if not self.elf.exists():
            raise LinkError(f"{self.elf} is not built (make pil-image)")
        self.params = ordered({**board_params(ctrl_cfg), **run_node_params(node_params, step_setpoint)})
        #: send nav as the sensors deliver it (set by sim.run for controller.nav = "wave_filter", WireLink)
        self.nav_samples = False
        self.handshake_timeout_s = handshake_timeout_s
        self.engage_timeout_s = engage_timeout_s
        self.last_in = self.ffi.new("dp_ctrl_in_t *")
        self.last_out = self.ffi.new("dp_ctrl_out_t *")
        self._closed = False
        self._handles: list[Any] = []
        self.proc: subprocess.Popen[bytes] | None = None
        self.tmp = tempfile.TemporaryDirectory(prefix="holdfast-pil-")
        self.log_path = Path(self.tmp.name) / "qemu.log"
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in close()
        self.reports: list[TickReport] = []
        self.cal: tuple[int, int, int] | None = None
        self.exit_code: int | None = None
        self.stop_frames: list[can.Message] = []
        self.k = 0
        self.k_node = 0
        self.n_engage_periods = 0
        self.mav_sent = 0
        self.can_sent = 0
        self.mav_got = 0
        self.can_got = 0
        self._tel = MavCodec(255, 190)  # reads the board's DEBUG_VECT internals (tau_c, d_hat, ...) off the line
        self.on_period: Callable[[float], None] | None = None
        # a lockstep board paced to the wall clock (the run loop asks for it with a ground station); a
        # timer-ticked board paces itself
        self.realtime = realtime and self.tick == "sync"
        self._t0_wall: float | None = None
        self.late = 0
        try:
            self._start()
            nav_world, nav_node = MemoryLink.pair()
            op_world, op_node = MemoryLink.pair()
            self._mav_ends: list[Any] = [nav_node, op_node]
            self._ext: Any = None
            if gcs:
                from .external import MavutilLink
                ext = MavutilLink(gcs)
                self._handles.append(ext)
                self._mav_ends.append(ext)
                self._ext = ext
                self.realtime = self.tick == "sync"  # a timer-ticked board paces itself
            fmax = list(f_max_N) if f_max_N is not None else [float(t["f_max_N"]) for t in ctrl_cfg["alloc"]["thr"]]
            self.world = World(self.bus, n_thr, fmax, op_world, nav_world, plan, datum, cmd_timeout_s, engage)
            # the parameters go out with the first period's bytes: the board applies them before its first tick
            for name, value in self.params.items():
                self.world.op.set_param(name, value)
        except Exception:
            self.close()
            raise

    # -------------------------------------------------------------------------------------------------------
    def _start(self) -> None:
        sh = f"enable=on,target=native,arg=pil,arg=tick={self.tick}"
        # sync: idle guest time is skipped (lockstep, exact counts); timer: idle guest time follows the host clock
        sleep = "off" if self.tick == "sync" else "on"
        argv = [os.environ.get("QEMU_ARM", "qemu-system-arm"), "-M", MACHINE, "-nographic", "-monitor", "none",
                "-serial", "pty", "-serial", "pty", "-serial", "pty", "-semihosting-config", sh,
                "-icount", f"shift={self.shift},align=off,sleep={sleep}", "-kernel", str(self.elf)]
        self.proc = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT)
        ptys: dict[int, str] = {}
        t_end = time.monotonic() + self.handshake_timeout_s
        while len(ptys) < 3:
            self._alive()
            if time.monotonic() > t_end:
                raise LinkError(f"QEMU did not open its serial ports:\n{self.log()}")
            for m in re.finditer(r"(/dev/pts/\d+) \(label serial(\d)\)", self.log()):
                ptys[int(m.group(2))] = m.group(1)
            time.sleep(0.02)  # start-up only: waiting for QEMU to print its pty names
        self.mav = _Pty(ptys[0])
        self._handles.append(self.mav)
        self.sync = _Pty(ptys[2])
        self._handles.append(self.sync)
        # python-can opens the CAN side exactly as it opens a USB-serial SLCAN adapter: C, S6, O
        self.bus = can.Bus(interface="slcan", channel=ptys[1], bitrate=500000, sleep_after_open=0.0)
        self._handles.append(self.bus)
        # the board said "R ..." at start, maybe before this end was open: ask until it answers
        t_end = time.monotonic() + self.handshake_timeout_s
        ready: list[str] = []
        while not ready or ready[0] != "R":
            if time.monotonic() > t_end:
                raise LinkError(f"the board did not answer on its sync line:\n{self.log()}")
            self.sync.write(b"?\n", 2.0)
            try:
                ready = self.sync.readline(0.5, self._alive).split()
            except LinkError:
                ready = []
        want = "1" if self.tick == "sync" else "0"
        if len(ready) != 5 or ready[0] != "R" or ready[4] != want:
            raise LinkError(f"the board's ready line is {' '.join(ready)!r}, expected 'R <cal x3> {want}'")
        self.cal = (int(ready[1]), int(ready[2]), int(ready[3]))
        r = (2 ** self.shift) * SYSCLK_HZ / 1e9
        measured = (self.cal[2] - self.cal[1]) / 1000.0
        if abs(measured - r) > 0.002 * r:
            raise LinkError(f"counter calibration {measured:.4f} ticks per instruction, {r:.4f} expected")

    def attach_gcs(self, sysid: int = 254) -> GroundStation:
        """A further ground station on the board's MAVLink UART (in memory on the host side: it sees every byte
        the board sends, and its bytes reach the board in the next period)."""
        gcs_world, gcs_node = MemoryLink.pair()
        self._mav_ends.append(gcs_node)
        return GroundStation(gcs_world, sysid=sysid, datum=self.world.nav.datum)

    def _alive(self) -> None:
        if self.proc is not None and self.proc.poll() is not None:
            raise LinkError(f"QEMU exited ({self.proc.returncode}):\n{self.log()}")

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def instructions(self, counts: int) -> int:
        """SysTick counts of one measured region -> instructions (the tools/wcet/qemu.py conversion)."""
        assert self.cal is not None
        r = (2 ** self.shift) * SYSCLK_HZ / 1e9
        return round((counts - self.cal[0]) / r) + 1

    @property
    def t_s(self) -> float:
        return self.k * self.dt_s

    # -------------------------------------------------------------------------------------------------------
    def _period(self, t: float, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float],
                f_fb: Sequence[float], alpha_fb: Sequence[float], avail_mask: int) -> int:
        t_wire = self.k_node * self.dt_s
        w = self.world
        ci = self.last_in
        for i in range(3):
            ci.eta[i], ci.nu[i], ci.eta_d[i] = eta[i], nu[i], eta_d[i]
        for i in range(self.n_thr):
            ci.f_fb_N[i], ci.alpha_fb_rad[i] = f_fb[i], alpha_fb[i]
        ci.avail_mask = avail_mask
        # 1. world -> wire: feedback frames (python-can slcan -> UART1), nav and operator bytes (UART0), strobe
        w.apply_faults(t)
        w.operate(t_wire, eta_d)
        self.can_sent += w.send_inputs(t, t_wire, eta, nu, f_fb, alpha_fb,
                                       fresh_samples(ci) if self.nav_samples else None)
        chunks = [end.read() for end in self._mav_ends]
        data = b"".join(chunks)
        if self._ext is not None and chunks[self._mav_ends.index(self._ext)]:
            w.gcs_in_charge = True  # an external GCS spoke: the built-in operator hands over
        if data:
            self.mav.write(data, self.handshake_timeout_s)
            self.mav_sent += len(data)
        if self.tick == "sync":
            self.sync.write(f"T {self.k_node} {self.mav_sent} {self.can_sent}\n".encode(), self.handshake_timeout_s)
        # 2. the board ticks; its report says how much it sent
        rep = self._report()
        if self.tick == "sync" and rep.k != self.k_node:
            raise LinkError(f"board tick {rep.k}, expected {self.k_node}")
        if self.tick == "timer":
            # the board ticks on its own clock: take every report that is in, the world follows the newest;
            # ticks the world did not see one by one are counted as late periods
            while b"\n" in self.sync._buf or select.select([self.sync.fd], [], [], 0.0)[0]:
                if b"\n" not in self.sync._buf:
                    self.sync._buf += self.sync.read_available()
                    continue
                self.reports.append(rep)
                rep = self._report()
                self.late += 1
            self.k_node = rep.k
        self.reports.append(rep)
        # 3. wire -> world: exactly the period's MAVLink bytes and CAN frames
        t_end = time.monotonic() + self.handshake_timeout_s
        tel = bytearray()
        while self.mav_got + len(tel) < rep.mav_tx:
            if select.select([self.mav.fd], [], [], max(0.0, min(0.5, t_end - time.monotonic())))[0]:
                tel += self.mav.read_available()
            elif time.monotonic() > t_end:
                raise LinkError(f"MAVLink handshake: {self.mav_got + len(tel)} of {rep.mav_tx} bytes")
            else:
                self._alive()
        self.mav_got += len(tel)
        if tel:
            for end in self._mav_ends:
                end.write(bytes(tel))
            self._internals(bytes(tel))
        while self.can_got < rep.can_tx:
            m = self.bus.recv(timeout=max(0.0, t_end - time.monotonic()))
            if m is None:
                raise LinkError(f"CAN handshake: {self.can_got} of {rep.can_tx} frames on SLCAN")
            self.can_got += 1
            w.drives.offer(m, t_wire)
        w.commands(t_wire, alpha_fb, self.last_out, self.n_thr)
        w.op.poll()
        self.k_node += 1
        return rep.status

    def _report(self) -> TickReport:
        line = self.sync.readline(self.handshake_timeout_s, self._alive).split()
        while line and line[0] == "R":  # a late answer to a start-up "?"
            line = self.sync.readline(self.handshake_timeout_s, self._alive).split()
        if len(line) != len(_K_FIELDS) + 1 or line[0] != "K":
            raise LinkError(f"unexpected line from the board: {' '.join(line)!r}")
        return TickReport(*(int(x) for x in line[1:]))

    def _internals(self, tel: bytes) -> None:
        """The controller's internals the board sends each AUTO tick (DEBUG_VECT, float32: what the board's
        dp_ctrl_out_t holds) into last_out, so the recorder and the metrics (tau_c) see the board's values."""
        out = self.last_out
        for m in self._tel.parse(tel):
            if m.get_type() != "DEBUG_VECT":
                continue
            name = m.name.rstrip("\x00") if isinstance(m.name, str) else str(m.name)
            if name in ("tau_c", "d_hat", "L_hat", "s_v", "chi"):
                v = getattr(out, name)
                v[0], v[1], v[2] = m.x, m.y, m.z

    def engage(self, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float], f_fb: Sequence[float],
               alpha_fb: Sequence[float], avail_mask: int) -> int:
        """As WireLink.engage: the operator switches DP on over MAVLink while the world holds its initial state."""
        n_max = int(round(self.engage_timeout_s / self.dt_s))
        for _ in range(n_max):
            self._period(0.0, eta, nu, eta_d, f_fb, alpha_fb, avail_mask)
            if not self.world.engage or self.world.ready(eta_d) or self.world.gcs_in_charge:
                self.n_engage_periods = self.k_node
                self._check_params()
                return 0
        raise LinkError(f"the board did not engage within {self.engage_timeout_s} s: acks {self.world.op.acks}, "
                        f"texts {self.world.op.statustexts}, status {self.world.drives.node_status}")

    def _check_params(self) -> None:
        op = self.world.op
        for name, value in self.params.items():
            pv = op.params.get(name)
            if pv is None or abs(pv.value - value) > 1e-6 * max(1.0, abs(value)):
                raise LinkError(f"parameter {name} = {value}: the board answered {pv}")

    def exchange(self, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float],
                 f_fb: Sequence[float], alpha_fb: Sequence[float], avail_mask: int) -> int:
        if self.on_period is not None:
            self.on_period(self.k * self.dt_s)
        if self.realtime:  # a ground station watches: absolute deadlines t0 + k dt on the wall clock
            now = time.monotonic()
            if self._t0_wall is None:
                self._t0_wall = now
            rem = self._t0_wall + self.k * self.dt_s - now
            if rem > 0:
                time.sleep(rem)
            elif rem < -0.5 * self.dt_s:
                self.late += 1
        st = self._period(self.k * self.dt_s, eta, nu, eta_d, f_fb, alpha_fb, avail_mask)
        self.k += 1
        return st

    # -------------------------------------------------------------------------------------------------------
    def measurements(self) -> dict[str, Any]:
        """Per-tick instructions of the run's periods (engage included) and the stack high-water mark."""
        if not self.reports:
            return {}
        phases = {name: [self.instructions(getattr(r, f"cnt_{name}")) for r in self.reports]
                  for name in ("rx", "tick", "tx")}
        total = [a + b + c for a, b, c in zip(phases["rx"], phases["tick"], phases["tx"], strict=True)]
        worst = max(range(len(total)), key=lambda i: total[i])
        return {"ticks": len(total), "shift": self.shift, "instructions_total": total,
                "phases": phases, "worst_k": worst, "worst_total": total[worst],
                "worst_phases": {n: v[worst] for n, v in phases.items()},
                "max_phase": {n: max(v) for n, v in phases.items()},
                "stack_hwm_bytes": max(r.stack_hwm for r in self.reports),
                "missed": self.reports[-1].missed,
                "mav_bytes_in_max": max(r.n_mav_rx for r in self.reports),
                "mav_bytes_out": self.mav_got, "can_frames_out": self.can_got,
                "lost": self.reports[-1].n_lost, "refused": self.reports[-1].n_refused}

    def counters(self) -> dict[str, int]:
        out: dict[str, int] = {}
        if self.reports:
            last = self.reports[-1]
            out.update(pil_ticks=len(self.reports), pil_missed=last.missed, pil_lost=last.n_lost,
                       pil_refused=last.n_refused, pil_stack_hwm=max(r.stack_hwm for r in self.reports),
                       pil_worst_tick_instr=max(self.instructions(r.cnt_rx) + self.instructions(r.cnt_tick) +
                                                self.instructions(r.cnt_tx) for r in self.reports))
        out["late_periods"] = self.late
        if hasattr(self, "world"):
            out.update(self.world.counters())
        return out

    def stop(self, timeout_s: float = 10.0) -> int | None:
        """Ask the board to stop ("X"): it sends one disabled zero command per thruster, reports how many frames it
        sent in all ("S n"); once they are read the board is let go ("Q") and exits with status 0."""
        if self.proc is None or self.proc.poll() is not None:
            return self.exit_code
        try:
            self.sync.write(b"X\n", 2.0)
            line = self.sync.readline(timeout_s, self._alive).split()
            while line and line[0] in ("R", "K"):
                line = self.sync.readline(timeout_s, self._alive).split()
            if len(line) != 2 or line[0] != "S":
                raise LinkError(f"unexpected stop report {' '.join(line)!r}")
            total = int(line[1])
            t_end = time.monotonic() + timeout_s
            while self.can_got < total and time.monotonic() < t_end:
                m = self.bus.recv(timeout=0.5)
                if m is not None:
                    self.can_got += 1
                    self.stop_frames.append(m)
            self.stop_frames = self.stop_frames[-self.n_thr:]  # a timer-ticked board may have ticked once more
            self.sync.write(b"Q\n", 2.0)
            self.exit_code = self.proc.wait(timeout=timeout_s)
        except (LinkError, OSError, can.CanError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
            self.exit_code = None
        return self.exit_code

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            if hasattr(self, "bus"):
                self.stop()
        finally:
            if self.proc is not None and self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()
            for h in reversed(self._handles):
                try:
                    h.shutdown() if isinstance(h, can.BusABC) else h.close()
                except Exception:  # noqa: BLE001 - closing must go on through every handle
                    pass
            self._handles.clear()
            self._log.close()
            self.tmp.cleanup()

