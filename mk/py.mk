# Python side: cffi modules over the firmware, pytest, lint and type-check.

PY_EXT := sil/holdfast_sil/.built
PY_EXT_DEPS := $(CORE_SRC) $(CORE_HDR) $(GEN_CFG_C) sil/holdfast_sil/_ffi_build.py $(wildcard firmware/node/*.c firmware/node/*.h) $(wildcard sil/csrc/*.c sil/csrc/*.h) firmware/node/holdfast.dbc sil/holdfast_sil/dbc.py $(wildcard config/vessels/*.toml)

# --vessels: the node (double) of every vessel file whose thrusters need their own DBC scaling (docs/vessels.md)
$(PY_EXT): $(PY_EXT_DEPS) | deps
	$(PY) -m holdfast_sil._ffi_build --variant all --vessels
	@touch $@

.PHONY: pybind test-py lint
pybind: $(PY_EXT)

# PYTEST_ARGS replaces the default selection, e.g. PYTEST_ARGS="tests/python/test_alloc_qp.py -x" (one pytest
# process). By default every test of tests/python runs once: the real-time ones (marked `realtime`: on the wall
# clock, mostly waiting) in RT_SHARDS processes beside the one process of all the others (tests/python/run-shards.sh).
PYTEST_ARGS ?=
RT_SHARDS ?= 3
# What the Python tests run besides the cffi modules: the Cortex-M4F replay image (test_wcet_tools.py; the rule is
# in mk/cross.mk, included after this fragment: hence the literal path).
PY_TEST_DEPS := $(PY_EXT) $(BUILD)/cross/cm4f/replay.elf
test-py: $(PY_TEST_DEPS)
ifeq ($(strip $(PYTEST_ARGS)),)
	bash tests/python/run-shards.sh $(PY) $(BUILD)/test-py $(RT_SHARDS)
else
	$(PY) -m pytest -q $(PYTEST_ARGS)
endif

lint: | deps
	$(PY) -m ruff check sil tools tests
	$(PY) -m mypy --config-file sil/pyproject.toml sil/holdfast_sil

TEST_TARGETS += test-py lint
