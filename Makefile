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

# The tests without a ROS graph take no time from each other: two at once, one per core (a test
# file stays on one worker, so its module fixtures run once). The graph tests keep the robot's
# clock against the wall and run one at a time, after them; both parts run whatever the first
# part's outcome.
UNTIMED := $(BIN)/python -m pytest -n 2 --dist loadfile

test: venv
	$(UNTIMED) -m 'not graph'; untimed=$$?; \
	$(BIN)/python -m pytest -m graph; graph=$$?; \
	test $$untimed -eq 0 && test $$graph -eq 0

# The quick tier: the algorithm, protocol and simulation tests, no ROS graph and no process.
quick: venv
	$(UNTIMED) -m 'not graph and not slow'

bench: venv
	$(BIN)/hexapod-compliance bench

lint: venv
	$(BIN)/python -m pytest -m linter

clean:
	rm -rf $(VENV) build install log .pytest_cache .hypothesis *.egg-info
