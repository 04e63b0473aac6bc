"""Recordings of the control step's inputs and outputs, replayed on the Cortex-M target (docs/wcet.md).

``holdfast-sil run SCENARIO --record PATH`` writes one; ``tools/wcet`` replays it in QEMU on the real
``dp_ctrl_step`` of the cross build, checks the outputs against the host float32 build and counts instructions.

File format, version 2 (little-endian, every field 4-byte aligned; version 1 had no measurement fields)::

    header, 32 bytes
      0  8s   magic  b"HFREC1\\r\\n"
      8  u16  version = 2
     10  u16  n_thr (1..DP_N_THR_MAX): the thrusters the record carries
     12  u16  real_bytes = 4 (reals are IEEE-754 float32)
     14  u16  source: which core produced the recorded outputs (0 float32, 1 double, 0xFFFF unknown)
     16  u32  cfg_len: 0 (replay with dp_ctrl_default_cfg) or sizeof(dp_ctrl_cfg_t) of the float32 build
     20  u32  rec_bytes = 140 + 16 n_thr
     24  u32  state_words: 0, or the number of state words after each SYNC record (tools/wcet/state.py)
     28  4x   reserved (zero)
    configuration: cfg_len bytes, the raw float32 dp_ctrl_cfg_t (host and target layouts are checked equal by
                   tools/wcet/layout.py at build time)
    records, rec_bytes each:
      u32 kind            1 STEP (dp_ctrl_step), 2 RESET (dp_ctrl_reset with these inputs), 3 INIT
                          (dp_ctrl_init with the header's configuration), 4 PROBE (a STEP plus the allocator
                          bound probe of the replay), 5 SYNC (a STEP from the state that follows the record:
                          state_words u32, the host's controller state before the step; conformance checks)
      inputs   f32 eta[3], nu[3], eta_d[3], eta_d_dot[3], eta_d_ddot[3], f_fb_N[n], alpha_fb_rad[n];
               u32 avail_mask; u32 meas_flags, f32 pos_lag_s, f32 hdg_lag_s (dp_ctrl_in_t: which measurements
               are fresh samples and their ages, read in WAVE_FILTER mode only)
      outputs  i32 status (-128 = not recorded), u32 flags, u32 alloc_iter,
               f32 f_cmd_N[n], alpha_cmd_rad[n], tau_c[3], d_hat[3], chi[3], s_v[3]

A recording without an INIT record is initialised once before its first step. Inputs are stored as float32,
which is what the target receives; a double-build run therefore replays the float32-rounded inputs.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import config as cfgmod
from .link import load_core, struct_dtype

MAGIC = b"HFREC1\r\n"
VERSION = 2
HEADER = struct.Struct("<8sHHHHIII4x")
KIND_STEP = 1
KIND_RESET = 2
KIND_INIT = 3
KIND_PROBE = 4
KIND_SYNC = 5
SOURCE_FLOAT = 0
SOURCE_DOUBLE = 1
SOURCE_UNKNOWN = 0xFFFF
STATUS_UNKNOWN = -128
#: most thrusters a record may carry (DP_N_THR_MAX of the default build)
N_THR_MAX = 8

_IN_VEC = ("eta", "nu", "eta_d", "eta_d_dot", "eta_d_ddot")
_OUT_VEC = ("tau_c", "d_hat", "chi", "s_v")
#: the estimator's measurement fields of dp_ctrl_in_t (read by the core in WAVE_FILTER mode only)
IN_MEAS = ("meas_flags", "pos_lag_s", "hdg_lag_s")


class RecordingError(ValueError):
    """A recording file is malformed or does not match what the reader expects."""


def record_dtype(n_thr: int) -> np.dtype:
    """numpy dtype of one record (exactly rec_bytes = 140 + 16 n_thr, no padding)."""
    if not 1 <= n_thr <= N_THR_MAX:
        raise RecordingError(f"n_thr = {n_thr}: expected 1..{N_THR_MAX}")
    n = n_thr
    fields: list[tuple[str, Any] | tuple[str, Any, Any]] = [("kind", "<u4")]
    fields += [(name, "<f4", (3,)) for name in _IN_VEC]
    fields += [("f_fb_N", "<f4", (n,)), ("alpha_fb_rad", "<f4", (n,)), ("avail_mask", "<u4"),
               ("meas_flags", "<u4"), ("pos_lag_s", "<f4"), ("hdg_lag_s", "<f4"),
               ("status", "<i4"), ("flags", "<u4"), ("alloc_iter", "<u4"),
               ("f_cmd_N", "<f4", (n,)), ("alpha_cmd_rad", "<f4", (n,))]
    fields += [(name, "<f4", (3,)) for name in _OUT_VEC]
    dt = np.dtype(fields)
    assert dt.itemsize == 140 + 16 * n
    return dt


def cfg_bytes(ctrl_cfg: dict[str, Any] | None) -> bytes:
    """The raw float32 ``dp_ctrl_cfg_t`` for a (derived) configuration dict: dp_ctrl_default_cfg() + overrides.

    Built with the host float32 core (``holdfast_sil._hf_core_f``), so the bytes are exactly what the float32
    host build would be initialised with; the target's layout is checked to be identical at build time.
    """
    if ctrl_cfg is None:
        return b""
    core = load_core("float")
    ffi, lib = core.ffi, core.lib
    c = ffi.new("dp_ctrl_cfg_t *")
    lib.dp_ctrl_default_cfg(c)
    cfgmod.fill_cffi(c, ctrl_cfg)
    return bytes(ffi.buffer(c))


def _struct_bytes(cdata: Any) -> bytes:
    """Raw bytes of a cffi struct pointer (any cffi module)."""
    import cffi  # type: ignore[import-untyped,unused-ignore]

    ffi = cffi.FFI()
    return bytes(ffi.buffer(cdata, ffi.sizeof(ffi.typeof(cdata).item)))


@dataclass
class Recording:
    """A recording read back: its header fields and the records as a structured numpy array."""

    n_thr: int
    source: int
    cfg: bytes
    records: np.ndarray
    states: np.ndarray | None = None  # one row of state words per SYNC record, in order

    @property
    def steps(self) -> np.ndarray:
        """The STEP, PROBE and SYNC records, in order."""
        k = self.records["kind"]
        return self.records[(k == KIND_STEP) | (k == KIND_PROBE) | (k == KIND_SYNC)]


class Recorder:
    """Append-only writer of a recording: ``Recorder(path, n_thr)``, ``append(ffi_in, ffi_out)`` per step,
    ``close()``.

    ``ffi_in`` / ``ffi_out`` are ``dp_ctrl_in_t *`` / ``dp_ctrl_out_t *`` cffi structs of either core build (their
    raw bytes are copied per step, at the cost of one memcpy, and decoded at close). ``ctrl_cfg`` (the derived
    configuration dict the controller was initialised with) is stored so that the replay initialises the target
    identically; without it the replay uses dp_ctrl_default_cfg(). ``source`` names the core that produced the
    outputs ('float', 'double'; default: detected from the struct's real type).
    """

    def __init__(self, path: Path | str, n_thr: int, ctrl_cfg: dict[str, Any] | None = None,
                 source: str | None = None, cfg: bytes | None = None) -> None:
        self.path = Path(path)
        self.n_thr = int(n_thr)
        self.dtype = record_dtype(self.n_thr)
        self._cfg = cfg if cfg is not None else cfg_bytes(ctrl_cfg)
        self._source = {"float": SOURCE_FLOAT, "double": SOURCE_DOUBLE, None: None}[source]
        self._pending: list[tuple[int, bytes, bytes | None, int]] = []
        self._layouts: dict[str, Any] = {}
        self._closed = False
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "wb")  # noqa: SIM115 (closed in close())
        self._fh.write(b"\0" * HEADER.size)  # header written at close (the source is known then)
        self._fh.write(self._cfg)
        self.n_records = 0

    # -- writing -------------------------------------------------------------------------------------------------

    def append(self, ffi_in: Any, ffi_out: Any, status: int | None = None, kind: int = KIND_STEP) -> None:
        """Record one step: its inputs, its outputs and (if known) the step's dp_status_t."""
        self._check_open()
        self._remember_layout("in", ffi_in)
        self._remember_layout("out", ffi_out)
        self._pending.append((kind, _struct_bytes(ffi_in), _struct_bytes(ffi_out),
                              STATUS_UNKNOWN if status is None else int(status)))
        self.n_records += 1
        if len(self._pending) >= 4096:
            self._drain()

    def reset(self, ffi_in: Any) -> None:
        """Record a dp_ctrl_reset (bumpless engage) with these inputs."""
        self._check_open()
        self._remember_layout("in", ffi_in)
        self._pending.append((KIND_RESET, _struct_bytes(ffi_in), None, 0))
        self.n_records += 1

    def init(self) -> None:
        """Record a dp_ctrl_init with the header's configuration (a fresh controller)."""
        self._check_open()
        self._drain()
        row = np.zeros(1, dtype=self.dtype)
        row["kind"] = KIND_INIT
        self._fh.write(row.tobytes())
        self.n_records += 1

    def append_arrays(self, rows: np.ndarray) -> None:
        """Append records already in record_dtype(n_thr) form (tools that build inputs directly)."""
        self._check_open()
        self._drain()
        if rows.dtype != self.dtype:
            raise RecordingError("append_arrays: rows do not have record_dtype(n_thr)")
        self._fh.write(np.ascontiguousarray(rows).tobytes())
        self.n_records += len(rows)

    def close(self) -> None:
        """Write what is pending and the header; idempotent."""
        if self._closed:
            return
        try:
            self._drain()
            src = self._source
            if src is None:
                src = self._layouts.get("source", SOURCE_UNKNOWN)
            self._fh.seek(0)
            self._fh.write(HEADER.pack(MAGIC, VERSION, self.n_thr, 4, src, len(self._cfg), self.dtype.itemsize, 0))
        finally:
            self._fh.close()
            self._closed = True

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- internals -----------------------------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise RecordingError("recorder is closed")

    def _remember_layout(self, which: str, cdata: Any) -> None:
        if which in self._layouts:
            return
        import cffi  # type: ignore[import-untyped,unused-ignore]

        ffi = cffi.FFI()
        ctype = ffi.typeof(cdata)
        if ctype.kind == "pointer":
            ctype = ctype.item
        self._layouts[which] = struct_dtype(ffi, ctype)
        if which == "in":
            real = dict(ctype.fields)["eta"].type.item.cname
            self._layouts["source"] = SOURCE_DOUBLE if real == "double" else SOURCE_FLOAT

    def _drain(self) -> None:
        if not self._pending:
            return
        din = self._layouts["in"]
        rows = np.zeros(len(self._pending), dtype=self.dtype)
        n = self.n_thr
        kinds = np.array([p[0] for p in self._pending], dtype=np.uint32)
        ins = np.frombuffer(b"".join(p[1] for p in self._pending), dtype=din)
        rows["kind"] = kinds
        for name in _IN_VEC:
            rows[name] = ins[name]
        rows["f_fb_N"] = ins["f_fb_N"][:, :n]
        rows["alpha_fb_rad"] = ins["alpha_fb_rad"][:, :n]
        rows["avail_mask"] = ins["avail_mask"]
        for name in IN_MEAS:
            rows[name] = ins[name]
        has_out = np.array([p[2] is not None for p in self._pending])
        if has_out.any():
            dout = self._layouts["out"]
            outs = np.frombuffer(b"".join(p[2] for p in self._pending if p[2] is not None), dtype=dout)
            sel = np.flatnonzero(has_out)
            rows["status"][sel] = [p[3] for p in self._pending if p[2] is not None]
            rows["flags"][sel] = outs["flags"]
            rows["alloc_iter"][sel] = outs["alloc_iter"]
            rows["f_cmd_N"][sel] = outs["f_cmd_N"][:, :n]
            rows["alpha_cmd_rad"][sel] = outs["alpha_cmd_rad"][:, :n]
            for name in _OUT_VEC:
                rows[name][sel] = outs[name]
        self._fh.write(rows.tobytes())
        self._pending.clear()


# -- reading and writing whole files ----------------------------------------------------------------------------

def read(path: Path | str) -> Recording:
    """Read a recording; raises RecordingError for a malformed file."""
    data = Path(path).read_bytes()
    if len(data) < HEADER.size:
        raise RecordingError(f"{path}: shorter than a header")
    magic, version, n_thr, real_bytes, source, cfg_len, rec_bytes, state_words = HEADER.unpack_from(data)
    if magic != MAGIC or version != VERSION or real_bytes != 4:
        raise RecordingError(f"{path}: not a version-{VERSION} float32 recording")
    dt = record_dtype(n_thr)
    if rec_bytes != dt.itemsize:
        raise RecordingError(f"{path}: record size {rec_bytes}, expected {dt.itemsize}")
    body = data[HEADER.size + cfg_len:]
    cfg = data[HEADER.size:HEADER.size + cfg_len]
    if state_words == 0:
        if len(body) % rec_bytes:
            raise RecordingError(f"{path}: truncated record at the end")
        return Recording(n_thr=n_thr, source=source, cfg=cfg, records=np.frombuffer(body, dtype=dt).copy())
    rows, states, pos = [], [], 0
    while pos < len(body):
        if pos + rec_bytes > len(body):
            raise RecordingError(f"{path}: truncated record at the end")
        row = np.frombuffer(body, dtype=dt, count=1, offset=pos)
        rows.append(row)
        pos += rec_bytes
        if int(row["kind"][0]) == KIND_SYNC:
            if pos + 4 * state_words > len(body):
                raise RecordingError(f"{path}: truncated state words at the end")
            states.append(np.frombuffer(body, dtype="<u4", count=state_words, offset=pos))
            pos += 4 * state_words
    st = np.array(states, dtype="<u4").reshape(-1, state_words)
    return Recording(n_thr=n_thr, source=source, cfg=cfg, records=np.concatenate(rows) if rows else
                     np.zeros(0, dtype=dt), states=st)


def write(path: Path | str, n_thr: int, records: np.ndarray, cfg: bytes = b"", source: int = SOURCE_UNKNOWN,
          states: np.ndarray | None = None) -> None:
    """Write a whole recording from records in record_dtype(n_thr) form; ``states`` (one row of u32 state words
    per SYNC record, in order) follow their SYNC records."""
    dt = record_dtype(n_thr)
    if records.dtype != dt:
        raise RecordingError("records do not have record_dtype(n_thr)")
    sync = np.flatnonzero(records["kind"] == KIND_SYNC)
    n_words = 0 if states is None else int(states.shape[1])
    if len(sync) != (0 if states is None else len(states)):
        raise RecordingError("one row of state words is needed per SYNC record")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with open(p, "wb") as fh:
        fh.write(HEADER.pack(MAGIC, VERSION, n_thr, 4, source, len(cfg), dt.itemsize, n_words))
        fh.write(cfg)
        if states is None:
            fh.write(np.ascontiguousarray(records).tobytes())
            return
        st = np.ascontiguousarray(states, dtype="<u4")
        start = 0
        for j, i in enumerate(sync):
            fh.write(np.ascontiguousarray(records[start:i + 1]).tobytes())
            fh.write(st[j].tobytes())
            start = int(i) + 1
        fh.write(np.ascontiguousarray(records[start:]).tobytes())


def new_records(n: int, n_thr: int, kind: int = KIND_STEP) -> np.ndarray:
    """n zeroed records of the given kind with every thruster available and unknown status."""
    rows = np.zeros(n, dtype=record_dtype(n_thr))
    rows["kind"] = kind
    rows["avail_mask"] = (1 << n_thr) - 1
    rows["status"] = STATUS_UNKNOWN
    return rows


def fill_cffi_in(rec: np.void, ffi_in: Any, n_thr: int) -> None:
    """Copy one record's inputs into a ``dp_ctrl_in_t *`` (either core build); unused thrusters get zeros."""
    for name in _IN_VEC:
        dst = getattr(ffi_in, name)
        src = rec[name]
        for i in range(3):
            dst[i] = float(src[i])
    nmax = len(ffi_in.f_fb_N)
    for i in range(nmax):
        ffi_in.f_fb_N[i] = float(rec["f_fb_N"][i]) if i < n_thr else 0.0
        ffi_in.alpha_fb_rad[i] = float(rec["alpha_fb_rad"][i]) if i < n_thr else 0.0
    ffi_in.avail_mask = int(rec["avail_mask"])
    ffi_in.meas_flags = int(rec["meas_flags"])
    ffi_in.pos_lag_s = float(rec["pos_lag_s"])
    ffi_in.hdg_lag_s = float(rec["hdg_lag_s"])

