# Set-up and the two main commands. Everything installs into .venv.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test test-all demo bench bench-docs lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	# Pinned: an unpinned torch pulls a multi-GB CUDA build; 2.13.0 is the CPU wheel.
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e '.[test]'
	# Compile the simulator's numba kernels once, so that the first gym.make is fast.
	$(BIN)/agilequad compile
	touch $(STAMP)

install: $(STAMP)

# The tests CI runs: the fast tier, and two slow tests sampled by date (tests/conftest.py), a
# pytest-xdist worker per core, one test file per worker at a time (module fixtures built once);
# `make test-all` runs the whole slow tier too (minutes-long trainings, a Ray cluster), serially.
test: $(STAMP)
	$(BIN)/python -m pytest -q --fast-tier --durations=15 -n auto --dist loadfile

test-all: $(STAMP)
	$(BIN)/python -m pytest -q

demo: $(STAMP)
	$(BIN)/agilequad demo

# Prints the simulator throughput; `make bench-docs` also writes it into docs/benchmarks.md.
bench: $(STAMP)
	$(BIN)/python benchmarks/sim_throughput.py --no-write

bench-docs: $(STAMP)
	$(BIN)/python benchmarks/sim_throughput.py

lint: $(STAMP)
	$(BIN)/ruff check agilequad tests benchmarks examples
	$(BIN)/ruff format --check agilequad tests benchmarks examples

clean:
	rm -rf $(VENV) build *.egg-info
