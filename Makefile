# One command each for a fresh machine: `make run` (the GA optimizer) and `make test`.
# `make run` tunes gains a real loop can run (objective pareto: one-period delay, actuator
# limits, 8 perturbed plants; SPEC 5.1); `make run OBJECTIVE=ise` runs the paper's settings.
SHELL := /bin/bash
PYTHON ?= python3
ROS := source env.sh &&
OBJECTIVE ?= pareto

.PHONY: setup run test test-fast lint bench soak clean

setup:
	@PYTHON=$(PYTHON) scripts/setup.sh

run: setup
	@$(ROS) ros2 run cyl_arm_ga optimizer --ros-args -p objective:=$(OBJECTIVE) $(ARGS)

lint: setup
	@$(ROS) ruff check .

# `make test`: the whole suite, what CI runs, on TEST_WORKERS processes (pytest-xdist; each
# test file stays on one worker, and each worker has ROS domains and `ros2` daemons of its
# own, so that they share no graph); the 15 slowest tests are listed at the end.
# `make test-fast`: the ROS-free part for the edit loop (the cores, the laws, the GA, the bag
# format, the message and CLI formats), under a minute: every test not marked `ros` or `slow`
# (pyproject.toml says what the marks mean, conftest.py sets `ros` on system tests).
TEST_WORKERS ?= 2
test: setup lint
	@$(ROS) python -m pytest -n $(TEST_WORKERS) --dist loadfile --durations=15 $(PYTEST_ARGS)

test-fast: setup
	@$(ROS) python -m pytest -n $(TEST_WORKERS) -m 'not ros and not slow' --durations=15 \
		$(PYTEST_ARGS)

# `make bench`: every figure against its baseline, written to bench/results.json and as the
# table of bench/README.md (BENCH_ARGS=--quick: fewer repeats; --only graph,ros: some figures)
bench: setup
	@$(ROS) python bench/run.py $(BENCH_ARGS)

# `make soak`: a long evaluation:=ros run on two workers (memory flat, no episode lost), then
# every worker process killed and stopped mid-episode (the suite takes one of each failure
# on each worker layout)
soak: setup
	@$(ROS) python bench/soak.py $(SOAK_ARGS)
	@$(ROS) CYL_ARM_SOAK=1 python -m pytest -n $(TEST_WORKERS) --durations=15 \
		tests/test_reliability.py -k killed_or_hung

clean:
	rm -rf .venv ros2_ws/build ros2_ws/install ros2_ws/log
