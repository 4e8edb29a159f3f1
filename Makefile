# Every target creates the virtual environment on first use and reinstalls when pyproject.toml changes.
PYTHON ?= python3
# host/'s many small dense solves: BLAS threads only contend for the two cores (ifproc's CLI sets the same).
export OPENBLAS_NUM_THREADS ?= 1
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run lint test test-fast bench clean iverilog

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/ifproc run

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

test: $(STAMP) iverilog
	$(BIN)/python -m pytest -q

# Everything but the tests marked slow (end-to-end runs, the paper figures, the long CLI runs).
test-fast: $(STAMP) iverilog
	$(BIN)/python -m pytest -q -m "not slow"

# The RTL tests (tests/rtl: the reference RTL under cocotb) simulate with Icarus Verilog, Debian's
# iverilog: installed here when it is missing and we are root (CI); otherwise they are skipped,
# and this says why.
iverilog:
	@command -v iverilog >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "make: installing Debian's iverilog for the RTL tests"; \
	    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq iverilog >/dev/null; } \
	      || echo "make: apt-get could not install iverilog: the RTL tests (tests/rtl) will be skipped"; \
	  else \
	    echo "make: iverilog is missing and this user cannot install it (not root or no apt-get): the RTL" \
	         "tests (tests/rtl) will be skipped; install it with: sudo apt-get install iverilog"; \
	  fi; }

bench: $(STAMP)
	$(BIN)/python benchmarks/bench.py --sweep --json out/bench.json
	$(BIN)/python benchmarks/bench_streams.py --json out/bench_streams.json
	$(BIN)/python benchmarks/bench_simulate.py --json out/bench_simulate.json
	$(BIN)/python benchmarks/bench_run.py --json out/bench_run.json

clean:
	rm -rf $(VENV) out .pytest_cache .hypothesis
