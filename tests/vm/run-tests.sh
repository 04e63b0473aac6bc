#!/bin/sh
# Everything `make test-vcan` runs inside the VM (tools/vm/vm-run), from the repository root, on a real vcan0:
#   sh tests/vm/run-tests.sh [PYTEST ARGS...]
# One Python process for all Python tests: interpreter start-up and imports cost seconds under TCG.
set -eu
start=$(date +%s)
echo "== [vm] can-utils smoke test"
sh tests/vm/test_vcan_smoke.sh
echo "== [vm] holdfastd: SIGTERM -> zero thrust"
sh tests/vm/test_holdfastd_signal.sh
echo "== [vm] pytest tests/vm"
# extra pytest arguments: this script's own (make test-vcan VM_PYTEST_ARGS=...), e.g. --deselect
sh tests/vm/run-pytest.sh tests/vm "$@"
echo "== [vm] all VM tests passed in $(( $(date +%s) - start )) s"
