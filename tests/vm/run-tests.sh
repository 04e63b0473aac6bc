#!/bin/sh
# Everything `make test-vcan` runs inside the VM (tools/vm/vm-run), from the repository root, on a real vcan0.
# One Python process for all Python tests: interpreter start-up and imports cost seconds under TCG.
set -eu
echo "== [vm] can-utils smoke test"
sh tests/vm/test_vcan_smoke.sh
if ls tests/vm/test_*.py >/dev/null 2>&1; then
    echo "== [vm] pytest tests/vm"
    .venv/bin/python -m pytest -q -p no:cacheprovider tests/vm ${HOLDFAST_VM_PYTEST_ARGS:-}
fi
