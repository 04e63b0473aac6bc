# Tests on a real SocketCAN vcan0 inside a QEMU (TCG) VM: tools/vm/ builds the initramfs and runs the VM,
# tests/vm/ is what runs inside it (tests/vm/run-tests.sh). See docs/transports.md.
#
#   make vm-initramfs   build $(BUILD)/vm/initramfs.cpio.gz (busybox + the virtio-9p modules)
#   make test-vcan      boot the VM and run tests/vm/ on vcan0 (part of make test); VM_PYTEST_ARGS= adds pytest
#                       arguments, e.g. VM_PYTEST_ARGS='--deselect tests/vm/test_vm_gcs.py' (the GCS slice, ~30 s)
#   make vm-gcs         MAVProxy's whole session against holdfastd on vcan0 (docs/gcs.md; not in make test)
#   make vm-faults      the campaign's thruster rows on holdfastd over vcan0 (docs/node.md; not in make test)
#   make vm-shell CMD=  run one command in the VM, e.g. make vm-shell CMD='candump -n 1 vcan0'

VM_DIR := $(BUILD)/vm
# The newest kernel that has both an image in /boot and a module tree (the VM needs vcan.ko and can-raw.ko).
VM_KVER ?= $(shell for k in $$(ls /lib/modules 2>/dev/null | sort -rV); do \
             [ -r /boot/vmlinuz-$$k ] && [ -f /lib/modules/$$k/modules.dep ] && { echo $$k; break; }; done)
VM_INITRD := $(VM_DIR)/initramfs.cpio.gz
VM_TIMEOUT ?= 420
VM_GCS_TIMEOUT ?= 1200
VM_FAULTS_TIMEOUT ?= 900
VM_RUN0 := tools/vm/vm-run --kver $(VM_KVER) --initrd $(VM_INITRD)
VM_RUN := $(VM_RUN0) --timeout $(VM_TIMEOUT)
# What the VM tests need built on the host before boot: the cffi modules (with the node) and holdfastd
# (mk/linux.mk, included after this fragment: hence the literal path).
VM_TEST_DEPS := $(VM_INITRD) $(PY_EXT) $(BUILD)/linux/holdfastd

$(VM_INITRD): tools/vm/mkinitramfs.sh tools/vm/init | deps
	@test -n "$(VM_KVER)" || { echo "vm: no kernel with /boot/vmlinuz-K and /lib/modules/K (linux-image-amd64)"; exit 1; }
	tools/vm/mkinitramfs.sh $@ $(VM_KVER)

.PHONY: vm-initramfs test-vcan vm-gcs vm-faults vm-shell
vm-initramfs: $(VM_INITRD)

test-vcan: $(VM_TEST_DEPS)
	$(VM_RUN) --log $(VM_DIR)/test-vcan.log -- sh tests/vm/run-tests.sh $(VM_PYTEST_ARGS)

# The heavier VM runs (minutes under TCG): their own targets, figures printed (make test-vcan runs a short slice
# of each). HOLDFAST_VM_SLOW scales the GCS session's timeouts and observation windows (default 10).
vm-gcs: $(VM_TEST_DEPS)
	$(VM_RUN0) --timeout $(VM_GCS_TIMEOUT) --log $(VM_DIR)/vm-gcs.log -- \
	    env HOLDFAST_VM_GCS=full sh tests/vm/run-pytest.sh tests/vm/test_vm_gcs.py

vm-faults: $(VM_TEST_DEPS)
	$(VM_RUN0) --timeout $(VM_FAULTS_TIMEOUT) --log $(VM_DIR)/vm-faults.log -- \
	    env HOLDFAST_VM_FAULTS=full sh tests/vm/run-pytest.sh tests/vm/test_vm_faults.py

vm-shell: $(VM_INITRD)
	$(VM_RUN) -- sh -c '$(CMD)'

TEST_TARGETS += test-vcan
