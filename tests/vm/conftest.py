"""tests/vm/ runs inside the test VM only (make test-vcan, make vm-gcs, make vm-faults): it needs a real vcan0."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

# the helpers shared with the host tests (tests/python/mavproxy_session.py)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if not Path("/sys/class/net/vcan0").exists():
        raise pytest.UsageError("tests/vm/ needs a real vcan0: run it with `make test-vcan` (tools/vm/vm-run)")
