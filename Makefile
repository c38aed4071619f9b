# One command each for a fresh machine: `make run` (the GA optimizer) and `make test`.
# `make run` tunes gains a real loop can run (objective pareto: one-period delay, actuator
# limits, 8 perturbed plants; SPEC 5.1); `make run OBJECTIVE=ise` runs the paper's settings.
SHELL := /bin/bash
PYTHON ?= python3
ROS := source env.sh &&
OBJECTIVE ?= pareto

.PHONY: setup run test lint bench clean

setup:
	@PYTHON=$(PYTHON) scripts/setup.sh

run: setup
	@$(ROS) ros2 run cyl_arm_ga optimizer --ros-args -p objective:=$(OBJECTIVE) $(ARGS)

lint: setup
	@$(ROS) ruff check .

# TEST_WORKERS=2: one worker process per core, each test file on one worker (about 7 min
# instead of 12); the default is one process, because two sources of chance failures were
# seen only with two workers (README, "On a fresh machine")
TEST_WORKERS ?= 0
test: setup lint
	@$(ROS) python -m pytest -n $(TEST_WORKERS) --dist loadfile $(PYTEST_ARGS)

bench: setup
	@$(ROS) python bench/run.py

clean:
	rm -rf .venv ros2_ws/build ros2_ws/install ros2_ws/log
