# Cortex-M cross build, the QEMU replay image, and the WCET / memory reports (docs/wcet.md).
#
#   make cross          static libraries for the Cortex-M4F and the Cortex-M7 (SP FPU): core, and the node when
#                       firmware/node/ has sources; plus the replay images (QEMU and DWT) that link them
#   make cross-check    the cross build with -Werror, then the link checks: no malloc/free/printf/sbrk and no
#                       double-precision arithmetic in the libraries or the linked image (symbols + disassembly),
#                       and the configuration layout shared by host and target
#   make wcet-selftest  the QEMU instruction counter against routines of known instruction count
#   make wcet           replay the scenarios and the adversarial inputs in QEMU; report + budgets
#   make size-report    text/data/bss per module, struct sizes, worst-case stack from the call graph
#
# Outputs: $(BUILD)/cross/<target>/ (libraries, images, .su/.ci files, map), $(BUILD)/wcet/ (report.json,
# report.md, recordings). Budgets: tools/wcet/budget.toml.

CROSS_PREFIX ?= arm-none-eabi-
CROSS_CC := $(CROSS_PREFIX)gcc
CROSS_AR := $(CROSS_PREFIX)ar
CROSS_DIR := $(BUILD)/cross
PORT_CM_DIR := firmware/port/cortex-m
WCET_DIR := $(BUILD)/wcet
WCET_TOOLS := tools/wcet
QEMU_ARM ?= qemu-system-arm
# instruction counting: one instruction = 2^shift ns of virtual time (docs/wcet.md)
WCET_ICOUNT_SHIFT ?= 10

CROSS_TARGETS := cm4f cm7
CROSS_ARCH_cm4f := -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb
CROSS_ARCH_cm7 := -mcpu=cortex-m7 -mfpu=fpv5-sp-d16 -mfloat-abi=hard -mthumb
QEMU_MACHINE_cm4f := mps2-an386
QEMU_MACHINE_cm7 := mps2-an500

# Same warning set as the host build, -Werror always; sections per function for --gc-sections; stack usage and
# call graph per object for tools/wcet/stack.py.
CROSS_CFLAGS := $(WARN) -Werror -O2 -g -ffunction-sections -fdata-sections -fno-common \
                -fstack-usage -fcallgraph-info=su -I$(CORE_DIR)
CROSS_LDFLAGS := -nostartfiles --specs=nano.specs -Wl,--gc-sections -Wl,--no-warn-rwx-segments \
                 -Wl,--no-warn-execstack -L$(PORT_CM_DIR)
CROSS_LDLIBS := -Wl,--start-group -lm -lc -lgcc -Wl,--end-group

# The node (firmware/node/): built once mk/node.mk defines NODE_SRC (its C sources), with NODE_INCLUDES (extra
# -I flags, e.g. the generated CAN and MAVLink codecs) and NODE_GEN_DEPS (generated headers to make first).
# The node's codecs are generated at build time, so its sources alone are not enough to cross-compile it.
# mk/node.mk is read after this file, so everything node-related here is expanded late: in recipes (which run
# after all makefiles are read), through a sub-make for the generated headers and the node libraries.
CROSS_NODE_DIR := firmware/node
CROSS_NODE_SRC = $(NODE_SRC)
CROSS_NODE_INC = -I$(CROSS_NODE_DIR) $(NODE_INCLUDES)
CROSS_HAVE_NODE = $(if $(strip $(CROSS_NODE_SRC)),1,0)

PORT_CM_COMMON := startup.c dp_semihost.c dp_cal.c dp_cal.S
PORT_CM_HDR := $(wildcard $(PORT_CM_DIR)/*.h)

# $(1) = target
define CROSS_TARGET_RULES
CROSS_OBJ_$(1) := $$(patsubst $(CORE_DIR)/%.c,$(CROSS_DIR)/$(1)/core/%.o,$(CORE_SRC)) \
                  $(CROSS_DIR)/$(1)/core/dp_default_cfg.o

$(CROSS_DIR)/$(1)/core/%.o: $(CORE_DIR)/%.c $(CORE_HDR)
	@mkdir -p $$(@D)
	$(CROSS_CC) $(CROSS_ARCH_$(1)) $(CROSS_CFLAGS) -c $$< -o $$@

$(CROSS_DIR)/$(1)/core/dp_default_cfg.o: $(GEN_CFG_C) $(CORE_HDR)
	@mkdir -p $$(@D)
	$(CROSS_CC) $(CROSS_ARCH_$(1)) $(CROSS_CFLAGS) -c $$< -o $$@

$(CROSS_DIR)/$(1)/libholdfast_core.a: $$(CROSS_OBJ_$(1))
	@rm -f $$@
	$(CROSS_AR) rcs $$@ $$^

$(CROSS_DIR)/$(1)/node/%.o: $(CROSS_NODE_DIR)/%.c $(CORE_HDR) $$(wildcard $(CROSS_NODE_DIR)/*.h)
	@mkdir -p $$(@D)
	$$(if $$(NODE_GEN_DEPS),@$$(MAKE) -s --no-print-directory $$(NODE_GEN_DEPS))
	$(CROSS_CC) $(CROSS_ARCH_$(1)) $(CROSS_CFLAGS) $$(CROSS_NODE_INC) -c $$< -o $$@

$(CROSS_DIR)/$(1)/libholdfast_node.a: $$(patsubst $(CROSS_NODE_DIR)/%.c,$(CROSS_DIR)/$(1)/node/%.o,$$(CROSS_NODE_SRC))
	@rm -f $$@
	$(CROSS_AR) rcs $$@ $$^

$(CROSS_DIR)/$(1)/port/%.o: $(PORT_CM_DIR)/%.c $(PORT_CM_HDR) $(CORE_HDR)
	@mkdir -p $$(@D)
	$(CROSS_CC) $(CROSS_ARCH_$(1)) $(CROSS_CFLAGS) -I$(PORT_CM_DIR) -c $$< -o $$@

$(CROSS_DIR)/$(1)/port/dp_cal_S.o: $(PORT_CM_DIR)/dp_cal.S
	@mkdir -p $$(@D)
	$(CROSS_CC) $(CROSS_ARCH_$(1)) -c $$< -o $$@

$(CROSS_DIR)/$(1)/port/dp_sizes.o: $(PORT_CM_DIR)/dp_sizes.c $(CORE_HDR) $$(wildcard $(CROSS_NODE_DIR)/*.h)
	@mkdir -p $$(@D)
	$$(if $$(filter 1,$$(CROSS_HAVE_NODE)),$$(if $$(NODE_GEN_DEPS),@$$(MAKE) -s --no-print-directory $$(NODE_GEN_DEPS)))
	$(CROSS_CC) $(CROSS_ARCH_$(1)) $(CROSS_CFLAGS) -I$(PORT_CM_DIR) $$(CROSS_NODE_INC) \
	  -DDP_HAVE_NODE=$$(CROSS_HAVE_NODE) -c $$< -o $$@

CROSS_PORT_OBJ_$(1) := $(CROSS_DIR)/$(1)/port/startup.o $(CROSS_DIR)/$(1)/port/dp_semihost.o \
                       $(CROSS_DIR)/$(1)/port/dp_cal.o $(CROSS_DIR)/$(1)/port/dp_cal_S.o

$(CROSS_DIR)/$(1)/port/dp_replay_state.o: $(CROSS_DIR)/dp_replay_state.c $(PORT_CM_HDR) $(CORE_HDR)
	@mkdir -p $$(@D)
	$(CROSS_CC) $(CROSS_ARCH_$(1)) $(CROSS_CFLAGS) -I$(PORT_CM_DIR) -c $$< -o $$@

# dp_ctrl_step once more with its DP_PHASE_MARK hooks on, under other names, for the replay's phase figures (the
# measured step is the production object of libholdfast_core.a)
CROSS_PHASED_RENAME := -DDP_PHASE_MARK_FN=dp_phase_mark -Ddp_ctrl_step=dp_ctrl_step_phased \
  -Ddp_ctrl_init=dp_ctrl_init_phased -Ddp_ctrl_reset=dp_ctrl_reset_phased -Ddp_ctrl_retune=dp_ctrl_retune_phased \
  -Ddp_ctrl_check_cfg=dp_ctrl_check_cfg_phased
$(CROSS_DIR)/$(1)/port/dp_ctrl_phased.o: $(CORE_DIR)/dp_ctrl.c $(CORE_HDR)
	@mkdir -p $$(@D)
	$(CROSS_CC) $(CROSS_ARCH_$(1)) $(CROSS_CFLAGS) $$(CROSS_PHASED_RENAME) -c $$< -o $$@

# QEMU replay image (SysTick under -icount) and the same replay for a real board (DWT CYCCNT)
$(CROSS_DIR)/$(1)/replay.elf: $$(CROSS_PORT_OBJ_$(1)) $(CROSS_DIR)/$(1)/port/dp_board_qemu.o \
                              $(CROSS_DIR)/$(1)/port/replay_main.o $(CROSS_DIR)/$(1)/port/dp_replay_state.o \
                              $(CROSS_DIR)/$(1)/port/dp_ctrl_phased.o \
                              $(CROSS_DIR)/$(1)/libholdfast_core.a \
                              $(PORT_CM_DIR)/mps2.ld $(PORT_CM_DIR)/cortex-m.ld
	$(CROSS_CC) $(CROSS_ARCH_$(1)) $(CROSS_LDFLAGS) -T mps2.ld -Wl,-Map=$$(@:.elf=.map) \
	  $$(filter %.o %.a,$$^) $(CROSS_LDLIBS) -o $$@

$(CROSS_DIR)/$(1)/replay-dwt.elf: $$(CROSS_PORT_OBJ_$(1)) $(CROSS_DIR)/$(1)/port/dp_board_dwt.o \
                                  $(CROSS_DIR)/$(1)/port/replay_main.o $(CROSS_DIR)/$(1)/port/dp_replay_state.o \
                                  $(CROSS_DIR)/$(1)/port/dp_ctrl_phased.o \
                              $(CROSS_DIR)/$(1)/libholdfast_core.a \
                                  $(PORT_CM_DIR)/board-example.ld $(PORT_CM_DIR)/cortex-m.ld
	$(CROSS_CC) $(CROSS_ARCH_$(1)) $(CROSS_LDFLAGS) -T board-example.ld -Wl,-Map=$$(@:.elf=.map) \
	  $$(filter %.o %.a,$$^) $(CROSS_LDLIBS) -o $$@

$(CROSS_DIR)/$(1)/selftest.elf: $$(CROSS_PORT_OBJ_$(1)) $(CROSS_DIR)/$(1)/port/dp_board_qemu.o \
                                $(CROSS_DIR)/$(1)/port/selftest_main.o $(PORT_CM_DIR)/mps2.ld $(PORT_CM_DIR)/cortex-m.ld
	$(CROSS_CC) $(CROSS_ARCH_$(1)) $(CROSS_LDFLAGS) -T mps2.ld -Wl,-Map=$$(@:.elf=.map) \
	  $$(filter %.o %.a,$$^) $(CROSS_LDLIBS) -o $$@

# (recursive: the node library joins once mk/node.mk has defined NODE_SRC)
# the node as a board links it (only once mk/node.mk has defined NODE_SRC; see node_main.c)
$(CROSS_DIR)/$(1)/port/node_main.o: $(PORT_CM_DIR)/node_main.c $(PORT_CM_HDR) $(CORE_HDR) $$(wildcard $(CROSS_NODE_DIR)/*.h)
	@mkdir -p $$(@D)
	$$(if $$(NODE_GEN_DEPS),@$$(MAKE) -s --no-print-directory $$(NODE_GEN_DEPS))
	$(CROSS_CC) $(CROSS_ARCH_$(1)) $(CROSS_CFLAGS) -I$(PORT_CM_DIR) $$(CROSS_NODE_INC) -c $$< -o $$@

$(CROSS_DIR)/$(1)/node.elf: $$(CROSS_PORT_OBJ_$(1)) $(CROSS_DIR)/$(1)/port/dp_board_qemu.o \
                            $(CROSS_DIR)/$(1)/port/node_main.o $(CROSS_DIR)/$(1)/libholdfast_core.a \
                            $(PORT_CM_DIR)/mps2.ld $(PORT_CM_DIR)/cortex-m.ld
	$(MAKE) -s --no-print-directory $(CROSS_DIR)/$(1)/libholdfast_node.a
	$(CROSS_CC) $(CROSS_ARCH_$(1)) $(CROSS_LDFLAGS) -T mps2.ld -Wl,-Map=$$(@:.elf=.map) \
	  $$(filter %.o,$$^) $(CROSS_DIR)/$(1)/libholdfast_node.a $(CROSS_DIR)/$(1)/libholdfast_core.a \
	  $(CROSS_LDLIBS) -o $$@

CROSS_LIBS_$(1) = $(CROSS_DIR)/$(1)/libholdfast_core.a $$(if $$(filter 1,$$(CROSS_HAVE_NODE)),$(CROSS_DIR)/$(1)/libholdfast_node.a)
CROSS_ALL_$(1) := $(CROSS_DIR)/$(1)/libholdfast_core.a $(CROSS_DIR)/$(1)/replay.elf $(CROSS_DIR)/$(1)/replay-dwt.elf \
                  $(CROSS_DIR)/$(1)/selftest.elf $(CROSS_DIR)/$(1)/port/dp_sizes.o
endef
$(foreach t,$(CROSS_TARGETS),$(eval $(call CROSS_TARGET_RULES,$(t))))

CROSS_ALL := $(foreach t,$(CROSS_TARGETS),$(CROSS_ALL_$(t)))

# The replay's loader of the host's controller state (conformance from the same state; tools/wcet/state.py)
$(CROSS_DIR)/dp_replay_state.c: $(CORE_HDR) $(WCET_TOOLS)/state.py | deps
	@mkdir -p $(@D)
	$(PY) $(WCET_TOOLS)/state.py --c $@

.PHONY: cross cross-check wcet wcet-selftest size-report

cross: $(CROSS_ALL)
	$(if $(filter 1,$(CROSS_HAVE_NODE)),@$(MAKE) -s --no-print-directory \
	  $(foreach t,$(CROSS_TARGETS),$(CROSS_DIR)/$(t)/libholdfast_node.a $(CROSS_DIR)/$(t)/node.elf) $(PSTORE_ELF))

# The configuration crosses from host to target as raw bytes: every field's offset must agree (generated check).
$(CROSS_DIR)/layout_check.c: $(PY_EXT) $(WCET_TOOLS)/layout.py
	@mkdir -p $(@D)
	$(PY) $(WCET_TOOLS)/layout.py --out $@

$(CROSS_DIR)/%/layout_check.o: $(CROSS_DIR)/layout_check.c $(CORE_HDR)
	$(CROSS_CC) $(CROSS_ARCH_$*) $(CROSS_CFLAGS) -c $< -o $@

cross-check: cross $(foreach t,$(CROSS_TARGETS),$(CROSS_DIR)/$(t)/layout_check.o) | deps
	$(PY) $(WCET_TOOLS)/symcheck.py $(foreach t,$(CROSS_TARGETS),$(CROSS_LIBS_$(t)) $(CROSS_DIR)/$(t)/replay.elf \
	  $(CROSS_DIR)/$(t)/replay-dwt.elf $(if $(filter 1,$(CROSS_HAVE_NODE)),$(CROSS_DIR)/$(t)/node.elf)) \
	  $(if $(filter 1,$(CROSS_HAVE_NODE)),$(PSTORE_ELF))
	$(PY) $(WCET_TOOLS)/stack.py --ci-dir $(CROSS_DIR)/cm4f --root dp_ctrl_step --budget $(WCET_TOOLS)/budget.toml
	$(if $(filter 1,$(CROSS_HAVE_NODE)),$(PY) $(WCET_TOOLS)/stack.py --ci-dir $(CROSS_DIR)/cm4f --root dp_node_tick \
	  --elf $(CROSS_DIR)/cm4f/node.elf)

wcet-selftest: $(foreach t,$(CROSS_TARGETS),$(CROSS_DIR)/$(t)/selftest.elf) | deps
	@set -e; for t in $(CROSS_TARGETS); do \
	  m=$$( [ $$t = cm4f ] && echo $(QEMU_MACHINE_cm4f) || echo $(QEMU_MACHINE_cm7) ); \
	  echo "== wcet-selftest [$$t on $$m]"; \
	  $(PY) $(WCET_TOOLS)/qemu.py --selftest --machine $$m --shift $(WCET_ICOUNT_SHIFT) --timeout 60 \
	    $(CROSS_DIR)/$$t/selftest.elf; \
	done

size-report: cross | deps
	@mkdir -p $(WCET_DIR)
	$(PY) $(WCET_TOOLS)/sizes.py --cross-dir $(CROSS_DIR) --out $(WCET_DIR)/sizes.json

# make wcet: the full measurement (the figures in README and docs/wcet.md); WCET_FLAGS=--quick for a smaller
# replay set. make test runs the quick set (test-wcet: shorter scenarios, a smaller search; the same budgets and
# the same conformance check, into $(WCET_DIR)-quick so a full report is not overwritten).
WCET_FLAGS ?=
wcet: cross $(PY_EXT) | deps
	$(PY) $(WCET_TOOLS)/wcet.py --cross-dir $(CROSS_DIR) --out $(WCET_DIR) --budget $(WCET_TOOLS)/budget.toml \
	  --shift $(WCET_ICOUNT_SHIFT) $(WCET_FLAGS)

.PHONY: test-wcet
test-wcet: cross $(PY_EXT) | deps
	$(PY) $(WCET_TOOLS)/wcet.py --cross-dir $(CROSS_DIR) --out $(WCET_DIR)-quick --budget $(WCET_TOOLS)/budget.toml \
	  --shift $(WCET_ICOUNT_SHIFT) --quick

TEST_TARGETS += cross-check wcet-selftest test-wcet

# ---- the parameter store on the flash-sector layer (dp_pstore_flash.c), run in QEMU on mps2-an386 ----
# mps2-an386 has no flash controller: pstore_main.c emulates two NOR sectors in RAM (erase to 0xFF, word
# programming that only clears bits, a power budget in words) and cuts a save after every word.
#
#   make test-pstore-qemu   build $(CROSS_DIR)/cm4f/pstore.elf and run it (exit 0 and "PSTORE PASS")
PSTORE_ELF := $(CROSS_DIR)/cm4f/pstore.elf
PSTORE_PORT_OBJ := $(CROSS_DIR)/cm4f/port/pstore_main.o $(CROSS_DIR)/cm4f/port/dp_pstore_flash.o

$(PSTORE_PORT_OBJ): $(CROSS_DIR)/cm4f/port/%.o: $(PORT_CM_DIR)/%.c $(PORT_CM_HDR) $(CORE_HDR) \
                    $(wildcard $(CROSS_NODE_DIR)/*.h)
	@mkdir -p $(@D)
	$(if $(NODE_GEN_DEPS),@$(MAKE) -s --no-print-directory $(NODE_GEN_DEPS))
	$(CROSS_CC) $(CROSS_ARCH_cm4f) $(CROSS_CFLAGS) -I$(PORT_CM_DIR) $(CROSS_NODE_INC) -c $< -o $@

$(PSTORE_ELF): $(CROSS_PORT_OBJ_cm4f) $(CROSS_DIR)/cm4f/port/dp_board_qemu.o $(PSTORE_PORT_OBJ) \
               $(CROSS_DIR)/cm4f/libholdfast_core.a $(PORT_CM_DIR)/mps2.ld $(PORT_CM_DIR)/cortex-m.ld
	$(MAKE) -s --no-print-directory $(CROSS_DIR)/cm4f/libholdfast_node.a
	$(CROSS_CC) $(CROSS_ARCH_cm4f) $(CROSS_LDFLAGS) -T mps2.ld -Wl,-Map=$(@:.elf=.map) \
	  $(filter %.o,$^) $(CROSS_DIR)/cm4f/libholdfast_node.a $(CROSS_DIR)/cm4f/libholdfast_core.a \
	  $(CROSS_LDLIBS) -o $@

.PHONY: test-pstore-qemu
test-pstore-qemu: $(PSTORE_ELF)
	@rc=0; timeout 600 $(QEMU_ARM) -M $(QEMU_MACHINE_cm4f) -nographic -monitor none -serial none \
	  -semihosting-config enable=on,target=native -kernel $(PSTORE_ELF) > $(CROSS_DIR)/cm4f/pstore.log 2>&1 \
	  || rc=$$?; cat $(CROSS_DIR)/cm4f/pstore.log; \
	  test $$rc -eq 0 && grep -q "^PSTORE PASS" $(CROSS_DIR)/cm4f/pstore.log

TEST_TARGETS += test-pstore-qemu
