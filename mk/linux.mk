# Linux port (firmware/port/linux/): holdfastd, the node as a native daemon on SocketCAN + UDP MAVLink at a fixed
# rate. Built on the float node and core libraries (the target's arithmetic). Its tests run on a real vcan0 in
# the test VM (mk/vm.mk, tests/vm/); on a host without CAN it starts and refuses the missing interface.
#
#   make holdfastd   $(BUILD)/linux/holdfastd

LINUX_DIR := firmware/port/linux
LINUX_SRC := $(wildcard $(LINUX_DIR)/*.c)
LINUX_HDR := $(wildcard $(LINUX_DIR)/*.h)
HOLDFASTD := $(BUILD)/linux/holdfastd
LINUX_CFLAGS = $(NODE_CFLAGS) -I$(LINUX_DIR)
LINUX_OBJ := $(patsubst $(LINUX_DIR)/%.c,$(BUILD)/linux/%.o,$(LINUX_SRC))

$(BUILD)/linux/%.o: $(LINUX_DIR)/%.c $(LINUX_HDR) $(NODE_HDR) $(CORE_HDR) $(NODE_GEN_DEPS)
	@mkdir -p $(@D)
	$(CC) $(LINUX_CFLAGS) -c $< -o $@

$(HOLDFASTD): $(LINUX_OBJ) $(BUILD)/host-float/libholdfast_node.a $(BUILD)/host-float/libholdfast_core.a
	$(CC) -o $@ $(LINUX_OBJ) $(BUILD)/host-float/libholdfast_node.a $(BUILD)/host-float/libholdfast_core.a -lm
	@cp $(CONFIG) $(@D)/holdfastd.toml  # the vessel file it was built from (the SIL's daemon link compares with it)

.PHONY: holdfastd
holdfastd: $(HOLDFASTD)

# On the host (no CAN in this kernel): the daemon must refuse what it cannot use, with a reason and status 1.
.PHONY: test-holdfastd
test-holdfastd: $(HOLDFASTD)
	@set -e; \
	out=$$($(HOLDFASTD) --can hfnope0 --duration-s 1 2>&1) && { echo "holdfastd ran without its CAN interface"; exit 1; }; \
	echo "$$out" | grep -q "cannot open SocketCAN hfnope0" || { echo "unexpected: $$out"; exit 1; }; \
	out=$$($(HOLDFASTD) --frobnicate 2>&1) && { echo "holdfastd accepted an unknown option"; exit 1; }; \
	echo "$$out" | grep -q "unknown option --frobnicate"; \
	out=$$($(HOLDFASTD) --datum 95,0 2>&1) && { echo "holdfastd accepted a datum at 95 deg"; exit 1; }; \
	echo "$$out" | grep -q "out of range"; \
	out=$$($(HOLDFASTD) --param LAW_K1_X=1000 --can hfnope0 2>&1) && { echo "holdfastd accepted K1 = 1000"; exit 1; }; \
	echo "$$out" | grep -q "parameter LAW_K1_X = 1000 refused"; \
	echo "test-holdfastd: refuses a missing interface, an unknown option, a bad datum, an out-of-range parameter"

TEST_TARGETS += test-holdfastd

# tests/python/test_holdfastd_udp.py runs the daemon on loopback UDP (--can none)
test-py: $(HOLDFASTD)
