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

.PHONY: holdfastd
holdfastd: $(HOLDFASTD)
