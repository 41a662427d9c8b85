PY  := .venv/bin/python
PIP := .venv/bin/pip
# Non-editable install: an editable (PEP 660) install skips data_files, so the
# ament index marker and share/axis_drive_ros/package.xml would not reach .venv.
# Reinstall whenever the lock or any packaged file changes.
PKG_FILES := setup.py setup.cfg package.xml resource/axis_drive_ros \
	$(shell find axis_drive_ros config launch scripts urdf foxglove -type f ! -name '*.pyc' 2>/dev/null)

.PHONY: venv run test bench mutation clean

venv: .venv/.installed

.venv/bin/python:
	python3 -m venv .venv

.venv/.installed: requirements.lock $(PKG_FILES) | .venv/bin/python
	$(PIP) install -r requirements.lock
	$(PIP) install --no-deps .
	rm -rf build *.egg-info
	touch $@

run: venv
	.venv/bin/axis-sim run --out runs/default --force

# The suite in TEST_JOBS pytest-xdist workers, each test file on one worker (its module
# fixtures made once; conftest gives each worker ROS domains of its own), then alone the
# tests that bound a wall time (marked wall_clock).  Files go out in collection order, the
# longest first (conftest.LONGEST_FIRST), not by number of tests.  The wall_clock pass
# collects only the files that name the marker: collecting the whole suite again cost
# ~17 CPU s (the test modules' imports), a dozen seconds of wall time alone.
TEST_JOBS ?= 2
WALL_CLOCK_FILES = $(shell grep -rl --include='test_*.py' wall_clock test)
# Bytecode caches written even where the environment says not to (PYTHONDONTWRITEBYTECODE):
# the suite's hundred-odd axis-sim subprocesses import this source tree, and each compiled
# it afresh (~0.15 CPU s a process; __pycache__/ is ignored by git).
test: export PYTHONDONTWRITEBYTECODE =
test: venv
	$(PY) -m ruff check axis_drive_ros test bench
	$(PY) -m pytest -q -n $(TEST_JOBS) --dist loadfile --no-loadscope-reorder \
		-m 'not wall_clock' test
	$(PY) -m pytest -q -m wall_clock $(WALL_CLOCK_FILES)

bench: venv
	$(PY) bench/core.py

# Mutation pass, not in CI (hours on 2 cores): mutmut writes mutated copies of the modules
# [tool.mutmut] in pyproject.toml names to mutants/ (the sources are not touched), runs the
# fast test subset named there against each, and lists the survivors.  Re-running resumes.
MUTATION_JOBS ?= 2
mutation: venv
	nice -n 19 .venv/bin/mutmut run --max-children $(MUTATION_JOBS)
	.venv/bin/mutmut results

clean:
	rm -rf .venv runs build install log mutants
