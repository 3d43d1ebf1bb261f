# Two commands on a fresh machine:  make demo   and   make test   (both run make setup).
SHELL := /bin/bash
.DEFAULT_GOAL := help
VENV := .venv
PY := $(VENV)/bin/python
BUILD := build/runtime

.PHONY: help setup test test-cpp test-python test-fixtures demo clean cross-aarch64 test-aarch64 package-aarch64

help:
	@echo "make demo    run the main job on a built-in short example (installs what it needs)"
	@echo "make test    run the whole test suite: C++ (ctest) and Python (pytest)"
	@echo "make setup   install/build everything (idempotent; slow parts cached in ~/.cache/hybrid_vio)"
	@echo "make cross-aarch64 / test-aarch64 / package-aarch64   the Jetson build (docs/deploy_jetson.md)"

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

# The aarch64 (Jetson) runtime: cross-built here, tested under qemu-user, packaged; not part of
# make test (docs/deploy_jetson.md).
cross-aarch64:
	@bash tools/setup/cross_aarch64.sh

test-aarch64: setup cross-aarch64
	@bash tools/cross/test_aarch64.sh

package-aarch64: cross-aarch64
	@tarball="$$(bash tools/cross/package.sh)" && bash tools/cross/check_package.sh "$$tarball"

clean:
	rm -rf build runs
