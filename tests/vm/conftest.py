"""tests/vm/ runs inside the test VM only (make test-vcan): it needs a real vcan0."""

from __future__ import annotations

from pathlib import Path

import pytest


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if not Path("/sys/class/net/vcan0").exists():
        raise pytest.UsageError("tests/vm/ needs a real vcan0: run it with `make test-vcan` (tools/vm/vm-run)")
