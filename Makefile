PY  := .venv/bin/python
PIP := .venv/bin/pip
# Non-editable install: an editable (PEP 660) install skips data_files, so the
# ament index marker and share/axis_drive_ros/package.xml would not reach .venv.
# Reinstall whenever the lock or any packaged file changes.
PKG_FILES := setup.py setup.cfg package.xml resource/axis_drive_ros \
	$(shell find axis_drive_ros config launch -type f ! -name '*.pyc' 2>/dev/null)

.PHONY: venv run test bench clean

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

test: venv
	$(PY) -m ruff check axis_drive_ros test bench
	$(PY) -m pytest -q test

bench: venv
	$(PY) bench/core.py

clean:
	rm -rf .venv runs build install log
