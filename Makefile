# Two commands for a fresh machine (CPython 3.11 on x86_64 Linux, for the ROS 2 Jazzy wheels):
#   make demo   set up .venv and run the main job
#   make test   set up .venv and run the test suite
VENV ?= .venv
PYTHON ?= python3
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
OUT ?= runs
# ROS 2 from PyPI: ament_index looks in the venv; tests stay on this machine.
ROS_ENV := AMENT_PREFIX_PATH=$(abspath $(VENV)) ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

.PHONY: setup demo demo-c0 reproduce test bench clean

setup: $(STAMP)

$(STAMP): requirements.txt requirements-test.txt setup.py setup.cfg package.xml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements-test.txt
	$(PY) -m pip install --quiet --no-deps -e .
	touch $(STAMP)

# The main job: the 4.3 scenario in closed loop, joint_2 locked at 6 s, recorded to MCAP.
demo: setup
	$(ROS_ENV) $(PY) -m fault_tolerant_planner demo --lock joint_2 --at 6.0

# The same without compensation, and the paper's tables and figures.
demo-c0: setup
	$(ROS_ENV) $(PY) -m fault_tolerant_planner demo --lock joint_2 --at 6.0 --c0

reproduce: setup
	$(ROS_ENV) $(PY) -m fault_tolerant_planner reproduce --plots $(OUT)/plots

test: setup
	$(ROS_ENV) ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-$$(( 100 + $$$$ % 100 ))} \
		$(PY) -m pytest -q test

bench: setup
	$(ROS_ENV) $(PY) bench/bench_offline.py

clean:
	rm -rf $(VENV) build install log .pytest_cache
