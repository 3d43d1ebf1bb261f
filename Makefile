# Two commands on a fresh machine:  make demo   and   make test   (both run make setup).
SHELL := /bin/bash
.DEFAULT_GOAL := help
VENV := .venv
PY := $(VENV)/bin/python
BUILD := build/runtime

.PHONY: help setup test test-cpp test-python test-fixtures demo clean

help:
	@echo "make demo    run the main job on a built-in short example (installs what it needs)"
	@echo "make test    run the whole test suite: C++ (ctest) and Python (pytest)"
	@echo "make setup   install/build everything (idempotent; slow parts cached in ~/.cache/hybrid_vio)"

setup:
	@bash tools/setup/all.sh

test-fixtures: setup
	@$(PY) -m export.fixtures $(BUILD)/test_fixtures

test-cpp: test-fixtures
	@cd $(BUILD) && ctest --output-on-failure --timeout 300

test-python: setup
	@$(PY) -m pytest -q

# Both suites always run; the target fails if either does.
test: test-fixtures
	@rc=0; (cd $(BUILD) && ctest --output-on-failure --timeout 300) || rc=1; \
	 $(PY) -m pytest -q || rc=1; exit $$rc

# hvio survey on a built-in simulated survey; ends with the report's tables and its path.
demo: setup
	@$(PY) -m hybrid_vio.cli.main demo --out runs/demo

clean:
	rm -rf build runs
