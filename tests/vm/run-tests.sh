#!/bin/sh
# Everything `make test-vcan` runs inside the VM (tools/vm/vm-run), from the repository root, on a real vcan0.
# One Python process for all Python tests: interpreter start-up and imports cost seconds under TCG.
set -eu
start=$(date +%s)
echo "== [vm] can-utils smoke test"
sh tests/vm/test_vcan_smoke.sh
echo "== [vm] holdfastd: SIGTERM -> zero thrust"
sh tests/vm/test_holdfastd_signal.sh
echo "== [vm] pytest tests/vm"
# shellcheck disable=SC2086 # HOLDFAST_VM_PYTEST_ARGS: words
sh tests/vm/run-pytest.sh tests/vm ${HOLDFAST_VM_PYTEST_ARGS:-}
echo "== [vm] all VM tests passed in $(( $(date +%s) - start )) s"
