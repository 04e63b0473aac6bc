# holdfast: the entry point for everything. `make help` lists the targets.
#
#   make deps    install what the project needs on a fresh Debian machine (apt packages, .venv from PyPI)
#   make sim     the main job: run the paper's experiments in SIL and write the report (build/report/)
#   make test    every test: C unit tests (float, double, ASan+UBSan), Python tests, lint
#   make cross   Cortex-M4F / M7 static libraries
#   make wcet    worst-case instruction counts, stack and memory on the Cortex-M4F (QEMU)
#   make ranges  range report of every state and signal of the step, declared ranges, Q formats (build/ranges/)
#   make capability  DP capability rose (time domain on Dask + quasi-static), build/capability/
#   make pil     the DP node's board image on an emulated Cortex-M4F in the loop (Case 2, default scheme)
#   make nav-bound  what any linear controller can reach at sea on a scenario's sensors (docs/nav.md)
#   make nav-gain-trial  the optimal estimator gains tried in the SIL over 50 seas (docs/nav.md)
#   make nav-dropout  what a 10 s GNSS dropout itself costs the vessel, over 100 seas (docs/nav.md)
#   make nav-vel-design  Doppler-log (velocity-aided) estimator gains designed and tried over 20 seas (docs/nav.md)
#   make holdfastd VESSEL=supply76   the node daemon for another vessel file (config/vessels/), docs/vessels.md
#
# Every fragment in mk/ appends its tests to TEST_TARGETS.

SHELL := /bin/bash
.DEFAULT_GOAL := help

BUILD ?= build
# Install stamps are per machine, not per vessel build
STAMPS := $(BUILD)/stamps
# VESSEL=NAME builds the firmware (core, node, holdfastd, cross images) from config/vessels/NAME.toml into
# $(BUILD)/vessel-NAME/ instead of the paper's ship (config/holdfast.toml) in $(BUILD)/; docs/vessels.md.
VESSEL ?=
ifneq ($(strip $(VESSEL)),)
CONFIG := config/vessels/$(VESSEL).toml
BUILD := $(BUILD)/vessel-$(VESSEL)
ifeq ($(wildcard $(CONFIG)),)
$(error VESSEL=$(VESSEL): no vessel file $(CONFIG))
endif
endif
VENV ?= .venv
PY := $(abspath $(VENV))/bin/python
CC ?= cc
JOBS ?= 2

TEST_TARGETS :=

include mk/deps.mk
include mk/core.mk
include mk/py.mk
-include mk/vectors.mk
-include mk/sil.mk
-include mk/alloc.mk
-include mk/cross.mk
-include mk/node.mk
-include mk/vm.mk
-include mk/linux.mk
-include mk/bench.mk
-include mk/ranges.mk
-include mk/capability.mk
-include mk/pil.mk

.PHONY: help test clean
help:
	@awk 'NR == 1 { next } /^# Every fragment/ { exit } { sub(/^# ?/, ""); print }' Makefile

# One group after another (the VM group is real time and loads the machine: nothing runs beside it; test-py runs its
# own real-time tests, which mostly wait, beside its other tests: mk/py.mk); each group's wall time is printed, so
# that the CI's time can be read off its log. TEST_PARALLEL: the groups that only compile and run
# host programs on simulated time (no wall clock, no recursive make), built and run with -j$(JOBS).
TEST_PARALLEL := test-c test-node fuzz-node
test: deps
	@t0=$$(date +%s); for g in $(TEST_TARGETS); do t=$$(date +%s); j=; \
	  case " $(TEST_PARALLEL) " in *" $$g "*) j=-j$(JOBS);; esac; \
	  $(MAKE) --no-print-directory $$j $$g || { echo "make test: $$g FAILED after $$(($$(date +%s) - t)) s"; exit 1; }; \
	  echo "make test: $$g passed in $$(($$(date +%s) - t)) s"; done; \
	  echo "make test: all test groups passed ($(TEST_TARGETS)) in $$(($$(date +%s) - t0)) s"

clean:
	rm -rf $(BUILD)
