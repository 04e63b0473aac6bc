# Allocator (firmware/core/dp_alloc.c) measurements. Its tests need no target here: tests/c/test_alloc.c runs in
# test-c (all four variants) and tests/python/test_alloc_*.py in test-py.
#
#   make alloc-bench                      iteration distribution, cap-hit rate, gap to daqp and to SLSQP
#   make alloc-bench ALLOC_BENCH_ARGS="--cases 2000 --variant float --slsqp 0"

ALLOC_BENCH_ARGS ?=

.PHONY: alloc-bench
alloc-bench: $(PY_EXT)
	$(PY) tools/alloc_bench.py $(ALLOC_BENCH_ARGS)
