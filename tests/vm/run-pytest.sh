#!/bin/sh
# pytest in the VM (tools/vm/vm-run), from the repository root: sh tests/vm/run-pytest.sh [PYTEST ARGS...]
# (default: all of tests/vm). One Python process: interpreter start-up and imports cost seconds under TCG.
set -eu
[ $# -gt 0 ] || set -- tests/vm
PYTHONPATH=sil${PYTHONPATH:+:$PYTHONPATH} exec .venv/bin/python -m pytest -q -s --color=no -p no:cacheprovider "$@"
