PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
# the package and what it needs to run (make demo); then the dev extras: the linters, the test runner and
# the clients the tests use (make test)
RUNTIME := $(VENV)/.installed-runtime
STAMP := $(VENV)/.installed

.PHONY: demo test test-fast lint bench checkpoints container-smoke clean

$(RUNTIME): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q -c constraints.txt -e .
	touch $(RUNTIME)

$(STAMP): $(RUNTIME)
	$(PIP) install -q -c constraints.txt -e '.[dev]'
	touch $(STAMP)

demo: $(RUNTIME)
	$(VENV)/bin/arena play tracker vs cpu --games 1 --seed 0 --points 5
	$(VENV)/bin/arena play mprl vs cpu --games 1 --seed 0 --points 5

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/pytest -q -n auto --dist loadgroup

test-fast: $(STAMP)
	$(VENV)/bin/pytest -q -n auto --dist loadgroup -m "not slow"

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

bench: $(STAMP)
	$(PY) benchmarks/throughput.py
	$(PY) benchmarks/reset_time.py
	$(PY) -m benchmarks.perception_accuracy
	$(PY) benchmarks/mpc_latency.py
	$(PY) benchmarks/pendulum_speed.py
	$(PY) benchmarks/tournament_scaling.py
	$(PY) benchmarks/dqn_throughput.py

checkpoints: $(STAMP)
	$(PY) scripts/make_checkpoints.py

container-smoke:
	PYTHON=$(PYTHON) scripts/container-smoke.sh

clean:
	rm -rf $(VENV)
