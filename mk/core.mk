# Firmware core: host builds (float32 default, double reference), C unit tests (cmocka), sanitizers, cppcheck.

CORE_DIR := firmware/core
CORE_SRC := $(wildcard $(CORE_DIR)/*.c)
CORE_HDR := $(wildcard $(CORE_DIR)/*.h)
GEN_DIR := $(BUILD)/gen
CONFIG ?= config/holdfast.toml
GEN_CFG_C := $(GEN_DIR)/dp_default_cfg.c

WARN := -std=c99 -Wall -Wextra -pedantic -Wmissing-prototypes -Wconversion -Wshadow -Wvla \
        -Wdouble-promotion -Wfloat-equal -Wstrict-prototypes -Wundef -Wcast-qual
CORE_CFLAGS := $(WARN) -Werror -O2 -g -I$(CORE_DIR)
# Tests may compare floats exactly and use cmocka's macros: relax only what cmocka's headers need.
TEST_CFLAGS := -std=c99 -Wall -Wextra -Wshadow -Wvla -Werror -O1 -g -I$(CORE_DIR) -Itests/c
SAN_FLAGS := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer

# variant name -> extra flags
VARIANT_float :=
VARIANT_double := -DDP_REAL_DOUBLE=1
VARIANT_san := -DDP_REAL_DOUBLE=1 $(SAN_FLAGS)
VARIANT_sanf := $(SAN_FLAGS)
CORE_VARIANTS := float double san sanf

C_TESTS := $(patsubst tests/c/%.c,%,$(wildcard tests/c/test_*.c))
C_TEST_SUPPORT := $(filter-out $(wildcard tests/c/test_*.c),$(wildcard tests/c/*.c))

$(GEN_CFG_C): $(CONFIG) tools/gen_config.py sil/holdfast_sil/config.py | deps
	@mkdir -p $(GEN_DIR)
	$(PY) tools/gen_config.py $(CONFIG) --c $@

# $(1) = variant
define CORE_VARIANT_RULES
$(BUILD)/host-$(1)/core/%.o: $(CORE_DIR)/%.c $(CORE_HDR)
	@mkdir -p $$(@D)
	$(CC) $(CORE_CFLAGS) $(VARIANT_$(1)) -c $$< -o $$@

$(BUILD)/host-$(1)/core/dp_default_cfg.o: $(GEN_CFG_C) $(CORE_HDR)
	@mkdir -p $$(@D)
	$(CC) $(CORE_CFLAGS) $(VARIANT_$(1)) -c $$< -o $$@

$(BUILD)/host-$(1)/libholdfast_core.a: $(patsubst $(CORE_DIR)/%.c,$(BUILD)/host-$(1)/core/%.o,$(CORE_SRC)) $(BUILD)/host-$(1)/core/dp_default_cfg.o
	@rm -f $$@
	ar rcs $$@ $$^

$(BUILD)/host-$(1)/tests/%: tests/c/%.c $(C_TEST_SUPPORT) $(BUILD)/host-$(1)/libholdfast_core.a $(wildcard tests/c/*.h)
	@mkdir -p $$(@D)
	$(CC) $(TEST_CFLAGS) $(VARIANT_$(1)) $$< $(C_TEST_SUPPORT) -o $$@ $(BUILD)/host-$(1)/libholdfast_core.a -lcmocka -lm

.PHONY: test-c-$(1)
test-c-$(1): $(addprefix $(BUILD)/host-$(1)/tests/,$(C_TESTS))
	@set -e; for t in $$^; do echo "== [$(1)] $$$$t"; HOLDFAST_VARIANT=$(1) $$$$t; done
endef
$(foreach v,$(CORE_VARIANTS),$(eval $(call CORE_VARIANT_RULES,$(v))))

.PHONY: core test-c cppcheck
core: $(foreach v,float double,$(BUILD)/host-$(v)/libholdfast_core.a)

test-c: $(addprefix test-c-,$(CORE_VARIANTS))

cppcheck:
	cppcheck --std=c99 --enable=warning,performance,portability --error-exitcode=1 --inline-suppr \
	  --suppress=missingIncludeSystem -q -I$(CORE_DIR) $(CORE_DIR)

TEST_TARGETS += test-c cppcheck
