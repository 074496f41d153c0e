# Two commands do all the set-up: `make demo` and `make test` (both create .venv on first use).
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

# DDS discovery stays on this machine (never multicast off it).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST

.PHONY: venv demo test bench lint clean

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

bench: venv
	$(BIN)/hexapod-compliance bench

lint: venv
	$(BIN)/python -m pytest -m linter

clean:
	rm -rf $(VENV) build install log .pytest_cache .hypothesis *.egg-info
