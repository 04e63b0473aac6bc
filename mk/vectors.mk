# Shared reference vectors (tests/vectors/*.txt) and the independent numpy reference that writes them.
#
#   make vectors              regenerate tests/vectors/ from tests/ref/reference.py (commit the result)
#   make test-vectors         check the committed vectors against a fresh generation; NITSM linear stability
#   make test-core-fastmath   test_math against dp_math.o / dp_model.o / dp_mathf.o built with -ffinite-math-only
#
# tests/ref/nav_ref.py writes the navigation estimator's nav_*.txt (tests/c/test_nav.c).
# The C tests (tests/c/test_{math,observer,ads,law}.c) and tests/python/test_core_vectors.py read the files.

VEC_DIR := tests/vectors
VEC_REF := tests/ref/reference.py
NAV_REF := tests/ref/nav_ref.py

.PHONY: vectors test-vectors test-core-fastmath
vectors: | deps
	$(PY) $(VEC_REF) --out $(VEC_DIR)
	$(PY) $(NAV_REF) --out $(VEC_DIR)

test-vectors: | deps
	$(PY) $(VEC_REF) --check $(VEC_DIR)
	$(PY) $(NAV_REF) --check $(VEC_DIR)
	$(PY) tests/ref/nitsm_linear.py --check

# dp_isfinite is a bit test so that -ffinite-math-only cannot fold it away: prove it on the real objects.
# (dp_mathf: the float build's sin, cos, pow that dp_math calls; its special values are bit tests as well)
FASTMATH_SRC := dp_math dp_model dp_mathf
FASTMATH_VARIANTS := float double

# $(1) = float | double
define FASTMATH_RULES
$(BUILD)/fastmath-$(1)/%.o: $(CORE_DIR)/%.c $(CORE_HDR)
	@mkdir -p $$(@D)
	$(CC) $(CORE_CFLAGS) $(VARIANT_$(1)) -ffinite-math-only -c $$< -o $$@

$(BUILD)/fastmath-$(1)/test_math: tests/c/test_math.c $(C_TEST_SUPPORT) $(wildcard tests/c/*.h) \
    $(patsubst %,$(BUILD)/fastmath-$(1)/%.o,$(FASTMATH_SRC))
	$(CC) $(TEST_CFLAGS) $(VARIANT_$(1)) -DHOLDFAST_FINITE_MATH=1 tests/c/test_math.c $(C_TEST_SUPPORT) \
	  $(patsubst %,$(BUILD)/fastmath-$(1)/%.o,$(FASTMATH_SRC)) -o $$@ -lcmocka -lm
endef
$(foreach v,$(FASTMATH_VARIANTS),$(eval $(call FASTMATH_RULES,$(v))))

test-core-fastmath: $(foreach v,$(FASTMATH_VARIANTS),$(BUILD)/fastmath-$(v)/test_math)
	@set -e; for t in $^; do echo "== [fastmath] $$t"; $$t; done

TEST_TARGETS += test-vectors test-core-fastmath
