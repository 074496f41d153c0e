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

# The graph tests keep the robot's clock against the wall: they run one at a time, and leave a
# third of the two cores idle on average. The tests without a ROS graph take no time from each
# other and fill that idle time beside them, two at a time (a test file stays on one worker, so its
# module fixtures run once), under SCHED_IDLE: they get a core only when no graph process wants it.
# Their report follows the graph tests'; both parts run whatever the other's outcome. A run in the
# background ignores Ctrl-C (as in any non-interactive shell): the traps stop it, its workers at
# their next test.
UNTIMED := $(BIN)/python -m pytest -n 2 --dist loadfile
UNTIMED_LOG := test-results/untimed.log

test: venv
	mkdir -p $(dir $(UNTIMED_LOG))
	trap 'kill $$untimed_pid 2>/dev/null' EXIT; trap 'exit 130' INT TERM; \
	chrt --idle 0 $(UNTIMED) -m 'not graph' > $(UNTIMED_LOG) 2>&1 & untimed_pid=$$!; \
	$(BIN)/python -m pytest -m graph; graph=$$?; \
	wait $$untimed_pid; untimed=$$?; cat $(UNTIMED_LOG); \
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
