# Every target makes its virtual environment when it is missing or older than pyproject.toml.
# The test venv (.venv) carries what a user installs (numpy 2); the benchmark peers pin numpy < 2,
# so `make bench*` installs them into a venv of their own (.venv-bench) and never touches .venv.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
BENCH_VENV := .venv-bench
BENCH_BIN := $(BENCH_VENV)/bin
BENCH_STAMP := $(BENCH_VENV)/.installed

.PHONY: demo test test-fast lint bench bench-quick bench-test clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/python -c 'import planner; planner.warm_up()'  # compile the planner's kernels (cached)
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/companion demo

lint: $(STAMP)
	$(BIN)/ruff check .

# Everything but the tests of the real peers (those run in the bench venv: `make bench-test`), in two
# processes, a test file each at a time (most end-to-end tests wait on sockets, not on the CPU).
test: lint
	$(BIN)/python -m pytest -m "not peers" -n 2 --dist loadfile

# The fast part: no real sockets, no subprocesses (seconds).
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not e2e and not peers"

$(BENCH_STAMP): pyproject.toml
	test -x $(BENCH_BIN)/python || $(PYTHON) -m venv $(BENCH_VENV)
	$(BENCH_BIN)/python -m pip install --quiet --upgrade pip
	$(BENCH_BIN)/python -m pip install --quiet -e '.[test,bench]'
	$(BENCH_BIN)/python -c 'import planner; planner.warm_up()'
	touch $(BENCH_STAMP)

# The peer adapters and the tiny benchmark set against the real peers.
bench-test: $(BENCH_STAMP)
	$(BENCH_BIN)/python -m pytest -q -m peers tests/bench

bench: bench-test
	$(BENCH_BIN)/python -m bench

bench-quick: bench-test
	$(BENCH_BIN)/python -m bench --quick

clean:
	rm -rf $(VENV) $(BENCH_VENV) build *.egg-info .pytest_cache .ruff_cache
