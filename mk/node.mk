# The DP node (firmware/node/): CAN and MAVLink codecs generated at build time, the node library in every host
# variant, its cmocka tests (tests/node/) and bounded libFuzzer runs of its CAN and MAVLink input paths.
#
#   make node        build/host-{float,double}/libholdfast_node.a
#   make test-node   cmocka tests of the node in every variant (float, double, ASan+UBSan)
#   make fuzz-node   libFuzzer on every tests/fuzz/fuzz_*.c target (node CAN, MAVLink, NMEA, parameter store,
#                    the core's step), FUZZ_SECONDS each (default 6: the CI slice; make fuzz-long is the campaign)
#   make fuzz-long   the long run: FUZZ_RUNS (default 10 million) executions of the CAN, MAVLink and core-step targets
#                    (one per make job: make -j3 fuzz-long runs them side by side)

NODE_DIR := firmware/node
NODE_DBC := $(NODE_DIR)/holdfast.dbc
ifneq ($(strip $(VESSEL)),)
# a vessel build (VESSEL=NAME, Makefile): the DBC with the vessel's thrust scaling (tools/codegen/gen_dbc.py)
NODE_DBC := $(GEN_DIR)/holdfast.dbc
$(NODE_DBC): $(NODE_DIR)/holdfast.dbc $(CONFIG) tools/codegen/gen_dbc.py sil/holdfast_sil/dbc.py | deps
	@mkdir -p $(dir $@)
	$(PY) tools/codegen/gen_dbc.py $(CONFIG) $@
endif
NODE_SRC := $(wildcard $(NODE_DIR)/*.c)
NODE_HDR := $(wildcard $(NODE_DIR)/*.h)
GEN_CAN_DIR := $(GEN_DIR)/can
GEN_MAV_DIR := $(GEN_DIR)/mavlink
GEN_CAN_H := $(GEN_CAN_DIR)/holdfast_can.h
GEN_MAV_H := $(GEN_MAV_DIR)/common/mavlink.h
# -isystem: the generated MAVLink library is compiled, not linted, by our warning set (its inline code trips
# -Wconversion and -Wcast-qual); the cantools codec is clean under the full set and is included normally.
NODE_INCLUDES := -I$(GEN_CAN_DIR) -isystem $(GEN_MAV_DIR)
NODE_GEN_DEPS := $(GEN_CAN_H) $(GEN_MAV_H)
NODE_CFLAGS = $(CORE_CFLAGS) -I$(NODE_DIR) $(NODE_INCLUDES)

NODE_TEST_DIR := tests/node
NODE_TESTS := $(patsubst $(NODE_TEST_DIR)/%.c,%,$(wildcard $(NODE_TEST_DIR)/test_*.c))
NODE_TEST_SUPPORT := $(filter-out $(wildcard $(NODE_TEST_DIR)/test_*.c),$(wildcard $(NODE_TEST_DIR)/*.c))
NODE_TEST_CFLAGS = $(TEST_CFLAGS) -I$(NODE_DIR) -I$(NODE_TEST_DIR) $(NODE_INCLUDES)

$(GEN_CAN_H): $(NODE_DBC) tools/codegen/gen_can.py | deps
	$(PY) tools/codegen/gen_can.py $(NODE_DBC) $(GEN_CAN_DIR)

# Regenerated when the pinned pymavlink changes (the venv stamp follows sil/requirements.txt).
$(GEN_MAV_H): tools/codegen/gen_mavlink.py $(STAMPS)/venv | deps
	@rm -rf $(GEN_MAV_DIR)
	$(PY) tools/codegen/gen_mavlink.py $(GEN_MAV_DIR) >/dev/null

.PHONY: node-gen
node-gen: $(NODE_GEN_DEPS)

# $(1) = variant
define NODE_VARIANT_RULES
$(BUILD)/host-$(1)/node/%.o: $(NODE_DIR)/%.c $(NODE_HDR) $(CORE_HDR) $(NODE_GEN_DEPS)
	@mkdir -p $$(@D)
	$(CC) $$(NODE_CFLAGS) $(VARIANT_$(1)) -c $$< -o $$@

$(BUILD)/host-$(1)/libholdfast_node.a: $(patsubst $(NODE_DIR)/%.c,$(BUILD)/host-$(1)/node/%.o,$(NODE_SRC))
	@rm -f $$@
	ar rcs $$@ $$^

$(BUILD)/host-$(1)/node-tests/%: $(NODE_TEST_DIR)/%.c $(NODE_TEST_SUPPORT) $(wildcard $(NODE_TEST_DIR)/*.h) \
                                 $(BUILD)/host-$(1)/libholdfast_node.a $(BUILD)/host-$(1)/libholdfast_core.a
	@mkdir -p $$(@D)
	$(CC) $$(NODE_TEST_CFLAGS) $(VARIANT_$(1)) $$< $(NODE_TEST_SUPPORT) -o $$@ \
	  $(BUILD)/host-$(1)/libholdfast_node.a $(BUILD)/host-$(1)/libholdfast_core.a -lcmocka -lm

.PHONY: test-node-$(1)
test-node-$(1): $(addprefix $(BUILD)/host-$(1)/node-tests/,$(NODE_TESTS))
	@set -e; for t in $$^; do echo "== [$(1)] $$$$t"; HOLDFAST_VARIANT=$(1) $$$$t; done
endef
$(foreach v,$(CORE_VARIANTS),$(eval $(call NODE_VARIANT_RULES,$(v))))

.PHONY: node test-node
node: $(foreach v,float double,$(BUILD)/host-$(v)/libholdfast_node.a)
test-node: $(addprefix test-node-,$(CORE_VARIANTS))

# ---- fuzzing (clang libFuzzer + ASan + UBSan), float build: the target's arithmetic ----
FUZZ_CC ?= clang
FUZZ_SECONDS ?= 6
# the long campaign (make fuzz-long): executions per target, and the targets it runs
FUZZ_RUNS ?= 10000000
FUZZ_LONG_TARGETS ?= fuzz_node_can fuzz_node_mavlink fuzz_core_step
# inputs up to 512 bytes in the long run: about 14 core steps, 50 CAN records or a few dozen MAVLink packets per
# input (libFuzzer's own default grows inputs to 4096 bytes, which only makes each execution longer)
FUZZ_LONG_MAX_LEN ?= 512
FUZZ_DIR := $(BUILD)/fuzz
FUZZ_FLAGS := -std=c99 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
              -I$(CORE_DIR) -I$(NODE_DIR) $(NODE_INCLUDES)
FUZZ_TARGETS := $(patsubst tests/fuzz/%.c,%,$(wildcard tests/fuzz/fuzz_*.c))

$(FUZZ_DIR)/%: tests/fuzz/%.c $(wildcard tests/fuzz/*.h) $(NODE_SRC) $(NODE_HDR) $(CORE_SRC) $(CORE_HDR) \
               $(GEN_CFG_C) $(NODE_GEN_DEPS)
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_FLAGS) $< $(NODE_SRC) $(CORE_SRC) $(GEN_CFG_C) -o $@ -lm

# The targets run JOBS at a time (each on its own core, FUZZ_SECONDS of wall time each: the same executions as one
# after another, in half the wall time on 2 cores); each target's figures are printed in order afterwards.
.PHONY: fuzz-node
fuzz-node: $(addprefix $(FUZZ_DIR)/,$(FUZZ_TARGETS))
	@set -e; printf '%s\n' $(FUZZ_TARGETS) | xargs -P $(JOBS) -I{} sh -c '\
	  mkdir -p $(FUZZ_DIR)/corpus-{} && \
	  $(FUZZ_DIR)/{} -max_total_time=$(FUZZ_SECONDS) -timeout=5 -rss_limit_mb=1024 -print_final_stats=1 \
	    $(FUZZ_DIR)/corpus-{} 2>$(FUZZ_DIR)/{}.log || { echo "== fuzz {} FAILED"; tail -50 $(FUZZ_DIR)/{}.log; exit 1; }'; \
	for f in $(FUZZ_TARGETS); do \
	  echo "== fuzz $$f ($(FUZZ_SECONDS) s)"; \
	  grep -E '^(Done|stat::number_of_executed_units|stat::new_units_added)' $(FUZZ_DIR)/$$f.log; \
	done

# The documented long run (issue: 10 million executions each for the CAN, MAVLink and core-step targets): the
# same binaries and corpora as fuzz-node, -runs=FUZZ_RUNS per target, one target per make job (`make -j3
# fuzz-long` runs the three side by side); prints each target's executions, new units and wall time, and fails at
# the first finding (its input in $(FUZZ_DIR)/crash-*, the log in $(FUZZ_DIR)/TARGET-long.log).
FUZZ_LONG_RUNS := $(addprefix fuzz-long-,$(FUZZ_LONG_TARGETS))
.PHONY: fuzz-long $(FUZZ_LONG_RUNS)
fuzz-long: $(FUZZ_LONG_RUNS)
$(FUZZ_LONG_RUNS): fuzz-long-%: $(FUZZ_DIR)/%
	@mkdir -p $(FUZZ_DIR)/corpus-$*
	@echo "== fuzz $* ($(FUZZ_RUNS) executions)"; s=$$(date +%s); \
	  $(FUZZ_DIR)/$* -runs=$(FUZZ_RUNS) -max_len=$(FUZZ_LONG_MAX_LEN) -timeout=5 -rss_limit_mb=1024 \
	    -print_final_stats=1 -artifact_prefix=$(FUZZ_DIR)/ $(FUZZ_DIR)/corpus-$* 2>$(FUZZ_DIR)/$*-long.log || \
	    { tail -50 $(FUZZ_DIR)/$*-long.log; exit 1; }; \
	  grep -E '^(Done|stat::number_of_executed_units|stat::new_units_added)' $(FUZZ_DIR)/$*-long.log | sed 's/^/$*: /'; \
	  echo "$*: $$(( $$(date +%s) - s )) s wall"

# mk/cross.mk (included before this file) declares the Cortex-M node libraries; their object lists can only be
# known here, where NODE_SRC is defined (prerequisites are expanded when a rule is read).
ifdef CROSS_TARGETS
$(foreach t,$(CROSS_TARGETS),$(eval $(CROSS_DIR)/$(t)/libholdfast_node.a: \
  $(patsubst $(NODE_DIR)/%.c,$(CROSS_DIR)/$(t)/node/%.o,$(NODE_SRC))))
endif

# The cffi modules (mk/py.mk) compile the node with these generated codecs.
$(PY_EXT): $(NODE_GEN_DEPS) $(NODE_DBC)

TEST_TARGETS += test-node fuzz-node
