"""Rules for every pytest run under tests/ (tests/python on the host, tests/vm in the test VM).

All tests are mandatory: under CI (the environment variable CI set to anything but "", "0" or "false") a skipped
test is a failure, so a suite cannot go green by not running part of itself. No test group here is optional;
a future one that must be would be named in README.md ("Optional test groups") and in OPTIONAL_GROUPS below,
and marked ``@pytest.mark.optional_group("name")``.
"""

from __future__ import annotations

import os
from collections.abc import Generator

import pytest

#: test groups README.md documents as optional (a skip there is not a failure under CI)
OPTIONAL_GROUPS: frozenset[str] = frozenset()


def under_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "optional_group(name): the test belongs to a group README.md calls optional")
    config.addinivalue_line("markers", "realtime: the test runs on the wall clock and mostly waits (make test-py runs "
                                       "these beside the others, tests/python/run-shards.sh)")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Generator[None, None, None]:
    outcome = yield
    rep: pytest.TestReport = outcome.get_result()
    if not (rep.skipped and under_ci()) or hasattr(rep, "wasxfail"):
        return
    marker = item.get_closest_marker("optional_group")
    if marker is not None and marker.args and marker.args[0] in OPTIONAL_GROUPS:
        return
    reason = rep.longrepr[2] if isinstance(rep.longrepr, tuple) else str(rep.longrepr)
    rep.outcome = "failed"
    rep.longrepr = f"skipped under CI (a skip is a failure unless README.md names its group optional): {reason}"
