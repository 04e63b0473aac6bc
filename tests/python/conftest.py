"""Shared pytest fixtures: the compiled firmware through cffi, in both arithmetic variants."""

from __future__ import annotations

import gc
import socket
import subprocess
import weakref
from types import ModuleType

import pytest
from holdfast_sil.link import load_core


@pytest.fixture(params=["double", "float"])
def core(request: pytest.FixtureRequest) -> ModuleType:
    """The core module, once per variant."""
    return load_core(request.param)


@pytest.fixture
def core_d() -> ModuleType:
    return load_core("double")


@pytest.fixture
def core_f() -> ModuleType:
    return load_core("float")


# Every socket and child process made in this test process, weakly (the leak check below counts these instead of
# scanning every object the interpreter holds, which with a full gc.collect() cost about 0.1 s per test).
_SOCKETS: weakref.WeakSet[socket.socket] = weakref.WeakSet()
_PROCESSES: weakref.WeakSet[subprocess.Popen] = weakref.WeakSet()


def _track(cls: type, registry: weakref.WeakSet) -> None:
    init = cls.__init__

    def __init__(self, *args, **kwargs):  # noqa: N807 (the class's own initialiser, wrapped)
        init(self, *args, **kwargs)
        registry.add(self)

    cls.__init__ = __init__


_track(socket.socket, _SOCKETS)  # socketpair, accept and fromfd construct through it too
_track(subprocess.Popen, _PROCESSES)


def _live(exact: bool) -> tuple[int, int]:
    """Open sockets and running child processes. Unreachable ones still count until a collection frees them, so
    an exact count collects first; a zero count needs no collection (nothing to free can lower it)."""
    if exact:
        gc.collect()
    socks = sum(1 for o in list(_SOCKETS) if o.fileno() != -1)
    procs = sum(1 for o in list(_PROCESSES) if o.poll() is None)
    return socks, procs


@pytest.fixture(autouse=True)
def _no_leaked_handles():
    """Fail a test that leaves a python-can bus, a socket or a child process open."""
    before = _live(exact=False)
    if before != (0, 0):
        before = _live(exact=True)
    yield
    after = _live(exact=False)
    if after[0] > before[0] or after[1] > before[1]:
        after = _live(exact=True)
    assert after[0] <= before[0], f"test leaked {after[0] - before[0]} open socket(s)"
    assert after[1] <= before[1], f"test leaked {after[1] - before[1]} running process(es)"
