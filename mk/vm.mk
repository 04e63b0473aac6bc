# Tests on a real SocketCAN vcan0 inside a QEMU (TCG) VM: tools/vm/ builds the initramfs and runs the VM,
# tests/vm/ is what runs inside it (tests/vm/run-tests.sh). See docs/transports.md.
#
#   make vm-initramfs   build $(BUILD)/vm/initramfs.cpio.gz (busybox + the virtio-9p modules)
#   make test-vcan      boot the VM and run tests/vm/ on vcan0 (part of make test)
#   make vm-shell CMD=  run one command in the VM, e.g. make vm-shell CMD='candump -n 1 vcan0'

VM_DIR := $(BUILD)/vm
# The newest kernel that has both an image in /boot and a module tree (the VM needs vcan.ko and can-raw.ko).
VM_KVER ?= $(shell for k in $$(ls /lib/modules 2>/dev/null | sort -rV); do \
             [ -r /boot/vmlinuz-$$k ] && [ -f /lib/modules/$$k/modules.dep ] && { echo $$k; break; }; done)
VM_INITRD := $(VM_DIR)/initramfs.cpio.gz
VM_TIMEOUT ?= 420
VM_RUN := tools/vm/vm-run --kver $(VM_KVER) --initrd $(VM_INITRD) --timeout $(VM_TIMEOUT)
# What the VM tests need built on the host before boot: the cffi modules (with the node) and holdfastd
# (mk/linux.mk, included after this fragment: hence the literal path).
VM_TEST_DEPS := $(VM_INITRD) $(PY_EXT) $(BUILD)/linux/holdfastd

$(VM_INITRD): tools/vm/mkinitramfs.sh tools/vm/init | deps
	@test -n "$(VM_KVER)" || { echo "vm: no kernel with /boot/vmlinuz-K and /lib/modules/K (linux-image-amd64)"; exit 1; }
	tools/vm/mkinitramfs.sh $@ $(VM_KVER)

.PHONY: vm-initramfs test-vcan vm-shell
vm-initramfs: $(VM_INITRD)

test-vcan: $(VM_TEST_DEPS)
	$(VM_RUN) --log $(VM_DIR)/test-vcan.log -- sh tests/vm/run-tests.sh

vm-shell: $(VM_INITRD)
	$(VM_RUN) -- sh -c '$(CMD)'

TEST_TARGETS += test-vcan
