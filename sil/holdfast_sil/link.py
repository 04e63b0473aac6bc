"""The harness's one exchange with the controller: send nav + thruster feedback, receive commands.

``ControllerLink`` is the interface the run loop uses; ``InProcessLink`` drives the compiled firmware core
(``dp_ctrl_step``) through cffi in lockstep. Transports (CAN thruster bus, MAVLink nav) implement the same
interface and expose the same ``last_in`` / ``last_out`` cffi structs (dp_ctrl_in_t / dp_ctrl_out_t) so that the
run loop, the logger and the recorder do not change with the transport.

:data:`TRANSPORTS` is the one table of transports (python-can's ``can.interfaces.BACKENDS`` is the model): name
-> the module and class that implement it, the options that make it out of that class, and what it can do.
``holdfast-sil run --transport``, docs/transports.md and the tests read it; :func:`make_link` builds from it.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import ModuleType, TracebackType
from typing import Any

import numpy as np

from . import config as cfgmod

VARIANTS = {"double": "holdfast_sil._hf_core_d", "float": "holdfast_sil._hf_core_f"}

def status_name(ffi: Any, st: int) -> str:
    """Name of a dp_status_t value as firmware/core/dp_types.h spells it: the cffi cdef is that header, preprocessed,
    so the names can never drift from the C side (an unknown value prints as its number)."""
    return str(ffi.string(ffi.cast("dp_status_t", int(st))))


_NP_PRIM = {"double": np.float64, "float": np.float32, "uint8_t": np.uint8, "uint16_t": np.uint16,
            "uint32_t": np.uint32, "int": np.intc, "int8_t": np.int8, "int32_t": np.int32}


def struct_dtype(ffi: Any, ctype: Any) -> np.dtype:
    """numpy dtype with the exact layout of a cffi struct type (a name such as ``"dp_ctrl_out_t"`` or a cffi
    ctype), so that a buffer of structs decodes with no copying. The recorder and the run loop share it."""
    ct = ffi.typeof(ctype) if isinstance(ctype, str) else ctype
    names, formats, offsets = [], [], []
    for fname, fld in ct.fields:
        ty = fld.type
        shape: tuple[int, ...] = ()
        while ty.kind == "array":
            shape += (ty.length,)
            ty = ty.item
        base = _NP_PRIM[ty.cname]
        names.append(fname)
        formats.append((base, shape) if shape else base)
        offsets.append(fld.offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": ffi.sizeof(ct)})


class LinkError(RuntimeError):
    """The controller could not be built, configured or reached."""


def load_core(variant: str = "double") -> ModuleType:
    """Import the cffi module of the firmware core; a clear error if ``make pybind`` has not been run."""
    try:
        return importlib.import_module(VARIANTS[variant])
    except KeyError as exc:
        raise LinkError(f"variant {variant!r}: expected one of {', '.join(VARIANTS)}") from exc
    except ImportError as exc:
        raise LinkError(f"cannot import {VARIANTS[variant]} ({exc}); build it with `make pybind`") from exc


class ControllerLink(ABC):
    """Send nav and thruster feedback, receive commands, one control period per call."""

    #: the cffi module whose ffi/lib define dp_ctrl_in_t / dp_ctrl_out_t
    core: ModuleType
    last_in: Any
    last_out: Any

    @abstractmethod
    def exchange(self, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float],
                 f_fb: Sequence[float], alpha_fb: Sequence[float], avail_mask: int) -> int:
        """Run one control period; returns the dp_status_t of the step (0 = DP_OK). Commands: ``last_out``."""

    @abstractmethod
    def engage(self, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float], f_fb: Sequence[float],
               alpha_fb: Sequence[float], avail_mask: int) -> int:
        """Bumpless engage before the first period (dp_ctrl_reset): seeds the previous command from feedback."""

    @abstractmethod
    def counters(self) -> dict[str, int]:
        """Event counters of the run so far (the controller's, and the wire's where there is one): name -> count."""

    @abstractmethod
    def close(self) -> None:
        """Release every handle (library state, sockets, processes)."""

    def __enter__(self) -> ControllerLink:
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None) -> None:
        self.close()


class InProcessLink(ControllerLink):
    """The compiled core called directly: dp_ctrl_default_cfg -> config overrides -> dp_ctrl_init -> dp_ctrl_step."""

    def __init__(self, ctrl_cfg: dict[str, Any], n_thr: int, variant: str = "double") -> None:
        self.core = load_core(variant)
        self.variant = variant
        ffi, lib = self.core.ffi, self.core.lib
        self.ffi, self.lib = ffi, lib
        self.n_thr = n_thr
        self.cfg = ffi.new("dp_ctrl_cfg_t *")
        lib.dp_ctrl_default_cfg(self.cfg)
        cfgmod.fill_cffi(self.cfg, ctrl_cfg)
        self.state = ffi.new("dp_ctrl_t *")
        st = lib.dp_ctrl_init(self.state, self.cfg)
        if st != 0:
            raise LinkError(f"dp_ctrl_init refused the configuration: {status_name(ffi, st)}")
        self.last_in = ffi.new("dp_ctrl_in_t *")
        self.last_out = ffi.new("dp_ctrl_out_t *")
        self._closed = False

    def _fill(self, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float], f_fb: Sequence[float],
              alpha_fb: Sequence[float], avail_mask: int) -> Any:
        ci = self.last_in
        # slice assignments: one call per vector (the run loop's per-step cost)
        ci.eta[0:3] = eta[0], eta[1], eta[2]
        ci.nu[0:3] = nu[0], nu[1], nu[2]
        ci.eta_d[0:3] = eta_d[0], eta_d[1], eta_d[2]
        n = self.n_thr
        ci.f_fb_N[0:n] = [f_fb[i] for i in range(n)]
        ci.alpha_fb_rad[0:n] = [alpha_fb[i] for i in range(n)]
        ci.avail_mask = avail_mask
        return ci

    def engage(self, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float], f_fb: Sequence[float],
               alpha_fb: Sequence[float], avail_mask: int) -> int:
        ci = self._fill(eta, nu, eta_d, f_fb, alpha_fb, avail_mask)
        return int(self.lib.dp_ctrl_reset(self.state, ci))

    def exchange(self, eta: Sequence[float], nu: Sequence[float], eta_d: Sequence[float],
                 f_fb: Sequence[float], alpha_fb: Sequence[float], avail_mask: int) -> int:
        ci = self._fill(eta, nu, eta_d, f_fb, alpha_fb, avail_mask)
        return int(self.lib.dp_ctrl_step(self.state, ci, self.last_out))

    def counters(self) -> dict[str, int]:
        s = self.state
        return {k: int(getattr(s, k)) for k in ("n_steps", "n_rej_naninf", "n_rej_range", "n_alloc_cap",
                                               "n_no_thruster", "n_upd_rejected")}

    def close(self) -> None:
        if self._closed:
            return
        for obj in (self.last_out, self.last_in, self.state, self.cfg):
            self.ffi.release(obj)
        self._closed = True


@dataclass(frozen=True)
class Transport:
    """One row of :data:`TRANSPORTS`.

    module, cls: where the :class:`ControllerLink` lives (imported on first use, so the table costs nothing);
    options: the constructor keywords that make this transport out of that class (a caller's keywords win);
    summary: one line for ``--help`` and the docs;
    wire: the node sits behind CAN + MAVLink, so the link takes wire faults (``plan=``) and ground stations
    (``gcs=``); lockstep: the run loop paces the node (deterministic), else the node runs in real time in its own
    process; needs: what the machine must provide: ``""`` nothing, ``"vcan0"`` a kernel with CAN (the test VM),
    ``"netns"`` a private network namespace (``unshare --net``; the CLI enters one by itself), ``"qemu"``
    ``qemu-system-arm`` and the board image (``make pil-image``, docs/pil.md).
    """

    module: str
    cls: str
    options: Mapping[str, Any]
    summary: str
    wire: bool
    lockstep: bool
    needs: str = ""


#: the transports, in the order the CLI and the docs list them
TRANSPORTS: dict[str, Transport] = {
    "inproc": Transport("holdfast_sil.link", "InProcessLink", {}, "the core (dp_ctrl_step) called directly",
                        wire=False, lockstep=True),
    "virtual": Transport("holdfast_sil.transport.lockstep", "WireLink", {"can_kind": "virtual"},
                         "the node (cffi) in process, python-can virtual bus, in-memory MAVLink",
                         wire=True, lockstep=True),
    "vcan": Transport("holdfast_sil.transport.lockstep", "WireLink", {"can_kind": "socketcan", "channel": "vcan0"},
                      "the node (cffi) in process, SocketCAN vcan0, in-memory MAVLink",
                      wire=True, lockstep=True, needs="vcan0"),
    "vcan-daemon": Transport("holdfast_sil.transport.daemon", "DaemonLink",
                             {"program": "holdfastd", "can_kind": "socketcan", "channel": "vcan0"},
                             "holdfastd in its own process, SocketCAN vcan0, MAVLink on UDP",
                             wire=True, lockstep=False, needs="vcan0"),
    "udp-multicast": Transport("holdfast_sil.transport.daemon", "DaemonLink",
                               {"program": "nodehost", "can_kind": "udp_multicast"},
                               "the node (Python port) in its own process, python-can udp_multicast in a private "
                               "network namespace, MAVLink on UDP", wire=True, lockstep=False, needs="netns"),
    "pil": Transport("holdfast_sil.transport.pil", "PilLink", {},
                     "the node's board image in QEMU mps2-an386, python-can slcan and MAVLink on UART ptys "
                     "(docs/pil.md)", wire=True, lockstep=True, needs="qemu"),
}


def make_link(kind: str, ctrl_cfg: dict[str, Any], n_thr: int, variant: str = "double",
              **options: Any) -> ControllerLink:
    """The link of transport ``kind`` (a key of :data:`TRANSPORTS`); ``options`` go to its class (wire transports:
    ``plan``, ``gcs``, ``channel``, ``node_params``, ...; see :class:`~holdfast_sil.transport.lockstep.WireLink`
    and :class:`~holdfast_sil.transport.daemon.DaemonLink`)."""
    t = TRANSPORTS.get(kind)
    if t is None:
        raise LinkError(f"transport {kind!r}: expected one of {', '.join(TRANSPORTS)}")
    if options and not t.wire:
        raise LinkError(f"transport {kind!r} takes no options (got {', '.join(sorted(options))})")
    cls = getattr(importlib.import_module(t.module), t.cls)
    link: ControllerLink = cls(ctrl_cfg, n_thr, variant, **{**t.options, **options})
    return link
