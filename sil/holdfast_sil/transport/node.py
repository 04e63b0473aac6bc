"""The compiled DP node (firmware/node) through cffi, and what a port does with it: feed, tick, drain.

:class:`NodeCore` owns one ``dp_node_t`` and exposes the node API of ``dp_node.h`` with Python types. It is used
in process by the lockstep links (:mod:`.links`) and by the Python port :mod:`.nodehost` (the node as its own
process over a python-can bus, the counterpart of the C daemon holdfastd for buses the kernel does not have).
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType
from typing import Any

from .. import config as cfgmod
from .. import dbc as dbcmod
from ..link import status_name
from .mavlink import DEFAULT_DATUM, datum_e7

#: cffi module names that may carry the node, per variant, in order of preference
NODE_MODULES = {"double": ("holdfast_sil._hf_node_d", "holdfast_sil._hf_core_d"),
                "float": ("holdfast_sil._hf_node_f", "holdfast_sil._hf_core_f")}


NODE_COUNTERS = ("n_time_backwards", "n_can_rx", "n_can_ignored", "n_can_txq_full", "n_mav_rx_bytes",
                 "n_mav_rx_msgs", "n_mav_crc", "n_mav_parse_err", "n_mav_unhandled", "n_mav_bad_payload",
                 "n_mav_tx_full", "n_auth_refused", "n_nav_ok", "n_nav_rejected", "n_nav_stale_ticks",
                 "n_param_set_ok", "n_param_set_rejected", "n_cmd_ok", "n_cmd_rejected", "n_mode_changes")
THR_COUNTERS = ("n_fb_ok", "n_fb_crc", "n_fb_seq", "n_fb_len", "n_fb_range", "n_timeouts", "n_faults")


class NodeUnavailable(RuntimeError):
    """The cffi node module is not built (``make pybind``) or lacks the node API."""


def load_node(variant: str = "double", factors: list[float] | None = None) -> ModuleType:
    """The first cffi module of the variant that exports dp_node_init. ``HOLDFAST_NODE_MODULE_D`` /
    ``HOLDFAST_NODE_MODULE_F`` name another module to try first (e.g. a sanitizer build of the node).
    factors: the thrust scaling a vessel's thrusters need (holdfast_sil.dbc); other than the shipped DBC's, the
    node built with that vessel's DBC (``_ffi_build --vessels``, part of ``make pybind``)."""
    if variant not in NODE_MODULES:
        raise NodeUnavailable(f"variant {variant!r}: expected one of {', '.join(NODE_MODULES)}")
    if factors is not None and not dbcmod.is_default(factors):
        name = f"{NODE_MODULES[variant][0]}_{dbcmod.signature(factors)}"
        try:
            mod = importlib.import_module(name)
        except ImportError as exc:
            raise NodeUnavailable(
                f"this vessel's thrusters need the CAN thrust scaling {', '.join(f'{f:g}' for f in factors)} N per "
                f"bit (its own DBC, docs/vessels.md); the node built with it, {name}, is not available ({exc}): "
                "`make pybind` builds it (double) for every vessel file in config/vessels/") from exc
        return mod
    errors = []
    override = os.environ.get("HOLDFAST_NODE_MODULE_" + ("D" if variant == "double" else "F"))
    for name in ((override,) if override else ()) + NODE_MODULES[variant]:
        try:
            mod = importlib.import_module(name)
        except ImportError as exc:
            errors.append(f"{name}: {exc}")
            continue
        if hasattr(mod.lib, "dp_node_init"):
            return mod
        errors.append(f"{name}: no dp_node_init")
    raise NodeUnavailable("no cffi module with the node API (build it with `make pybind`): " + "; ".join(errors))


class NodeCore:
    """One node: dp_node_default_cfg -> controller config from the TOML dict -> datum -> dp_node_init."""

    def __init__(self, ctrl_cfg: dict[str, Any] | None, t0_us: int, variant: str = "double",
                 datum: tuple[float, float] | None = DEFAULT_DATUM, params: dict[str, float] | None = None) -> None:
        self.factors = dbcmod.thrust_factors(ctrl_cfg) if ctrl_cfg is not None else None
        self.mod = load_node(variant, self.factors)
        self.ffi, self.lib = self.mod.ffi, self.mod.lib
        ffi, lib = self.ffi, self.lib
        self.cfg = ffi.new("dp_node_cfg_t *")
        lib.dp_node_default_cfg(self.cfg)
        if ctrl_cfg is not None:
            cfgmod.fill_cffi(self.cfg.ctrl, ctrl_cfg)
        if datum is not None:
            lat, lon = datum_e7(datum)
            self.cfg.datum_set = 1
            self.cfg.datum_lat_e7 = lat
            self.cfg.datum_lon_e7 = lon
        self.node = ffi.new("dp_node_t *")
        st = lib.dp_node_init(self.node, self.cfg, t0_us)
        if st != 0:
            raise RuntimeError(f"dp_node_init refused the configuration: {status_name(ffi, st)}")
        for name, value in (params or {}).items():
            st = lib.dp_node_param_set(self.node, name.encode(), float(value))
            if st != 0:
                raise RuntimeError(f"parameter {name} = {value} refused: {status_name(ffi, st)}")
        self.n_thr = int(self.node.cfg.ctrl.alloc.n_thr)
        self.dt_s = float(self.node.cfg.ctrl.dt_s)
        #: NMEA 0183 lines (nav_protocol "nmea"): one parser each, the GNSS receiver's and the gyrocompass's
        self.nmea: list[Any] = []
        self._frames = ffi.new("dp_can_frame_t[]", 64)
        self._mavbuf = ffi.new("uint8_t[]", 8192)
        self._data = ffi.new("uint8_t[8]")
        self.last_status = 0
        self._closed = False

    # ---------------------------------------------------------------------------------------------- port API
    def rx_can(self, can_id: int, data: bytes, t_us: int) -> int:
        n = len(data)
        if n > 8:
            return int(self.lib.dp_node_rx_can(self.node, can_id, self.ffi.NULL, n, t_us))
        self.ffi.memmove(self._data, data, n)
        return int(self.lib.dp_node_rx_can(self.node, can_id, self._data, n, t_us))

    def rx_mavlink(self, data: bytes, t_us: int) -> int:
        if not data:
            return 0
        return int(self.lib.dp_node_rx_mavlink(self.node, data, len(data), t_us))

    def open_nmea(self, n_lines: int = 2) -> None:
        """n_lines NMEA parsers with the default configuration (dp_nmea_default_cfg), for rx_nmea."""
        for _ in range(n_lines):
            cfg = self.ffi.new("dp_nmea_cfg_t *")
            self.lib.dp_nmea_default_cfg(cfg)
            p = self.ffi.new("dp_nmea_t *")
            st = self.lib.dp_nmea_init(p, cfg)
            if st != 0:
                raise RuntimeError(f"dp_nmea_init refused the default configuration: {status_name(self.ffi, st)}")
            self.nmea.append(p)

    def rx_nmea(self, line: int, data: bytes, t_us: int) -> int:
        """Bytes received on NMEA line ``line`` (dp_node_rx_nmea)."""
        if not data:
            return 0
        return int(self.lib.dp_node_rx_nmea(self.node, self.nmea[line], data, len(data), t_us))

    def tick(self, t_us: int) -> int:
        self.last_status = int(self.lib.dp_node_tick(self.node, t_us))
        return self.last_status

    def stop(self) -> list[tuple[int, bytes]]:
        """dp_node_stop: STANDBY and one disabled zero-thrust command per thruster; returns those frames."""
        st = int(self.lib.dp_node_stop(self.node))
        if st != 0:
            raise RuntimeError(f"dp_node_stop failed: status {st}")
        return self.tx_can()

    def tx_can(self) -> list[tuple[int, bytes]]:
        out: list[tuple[int, bytes]] = []
        while True:
            n = int(self.lib.dp_node_tx_can(self.node, self._frames, 64))
            for i in range(n):
                f = self._frames[i]
                out.append((int(f.id), bytes(self.ffi.buffer(f.data, f.len))))
            if n < 64:
                return out

    def tx_mavlink(self) -> bytes:
        chunks: list[bytes] = []
        while True:
            n = int(self.lib.dp_node_tx_mavlink(self.node, self._mavbuf, 8192))
            if n == 0:
                return b"".join(chunks)
            chunks.append(bytes(self.ffi.buffer(self._mavbuf, n)))

    # ---------------------------------------------------------------------------------------------- state
    @property
    def mode(self) -> int:
        return int(self.node.mode)

    @property
    def alarms(self) -> int:
        return int(self.node.alarms)

    @property
    def avail_mask(self) -> int:
        return int(self.node.avail_mask)

    @property
    def out(self) -> Any:
        """dp_ctrl_out_t of the last control step (cffi struct inside the node)."""
        return self.node.out

    def setpoint(self) -> tuple[float, float, float]:
        sp = self.node.sp
        return float(sp[0]), float(sp[1]), float(sp[2])

    def param_get(self, name: str) -> float:
        v = self.ffi.new("float *")
        st = self.lib.dp_node_param_get(self.node, name.encode(), v, self.ffi.NULL)
        if st != 0:
            raise KeyError(name)
        return float(v[0])

    def counters(self) -> dict[str, int]:
        n = self.node
        out = {k: int(getattr(n, k)) for k in NODE_COUNTERS}
        out["mode"] = int(n.mode)
        out["alarms"] = int(n.alarms)
        out["ctrl_n_steps"] = int(n.ctrl.n_steps)
        for i in range(self.n_thr):
            t = n.thr[i]
            for k in THR_COUNTERS:
                out[f"thr{i}_{k}"] = int(getattr(t, k))
            out[f"thr{i}_available"] = int(t.available)
            out[f"thr{i}_reason"] = int(t.reason)
        return out

    def close(self) -> None:
        """Drop the node. Its memory goes with the last reference (no ffi.release: a cffi view into the node
        taken by a caller, e.g. ``out``, would otherwise point into freed memory)."""
        self._closed = True
