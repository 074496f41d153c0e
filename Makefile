# Two commands do all the set-up: `make demo` and `make test` (both create .venv on first use);
# `make quick` is the quick tier of the tests.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

# DDS discovery stays on this machine (never multicast off it).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST

.PHONY: venv demo test quick bench lint clean

venv: $(STAMP)

$(STAMP): requirements.txt requirements-dev.txt constraints.txt setup.py setup.cfg
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	# A pinned pip: older ones install the editable package's scripts in lib/, not bin/.
	$(BIN)/python -m pip install --quiet pip==26.3
	$(BIN)/python -m pip install --quiet -r requirements-dev.txt -c constraints.txt
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

demo: venv
	$(BIN)/hexapod-compliance demo

test: venv
	$(BIN)/python -m pytest

# The quick tier: the algorithm, protocol and simulation tests, no ROS graph and no process.
quick: venv
	$(BIN)/python -m pytest -m 'not graph and not slow'

bench: venv
	$(BIN)/hexapod-compliance bench

lint: venv
	$(BIN)/python -m pytest -m linter

clean:
	rm -rf $(VENV) build install log .pytest_cache .hypothesis *.egg-info
