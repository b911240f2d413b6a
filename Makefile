# virtual_kc developer entry points. Everything runs inside .venv (created on first use).
#
#   make rig SEQUENCE=lateral.yaml [MODEL=car.yaml] [ARGS="..."]   run the ROS 2 rig node
#   make test                                                       run the whole test suite
#   make venv | bench | bench-smoke | clean | distclean | help

SHELL := /bin/bash
.DEFAULT_GOAL := help

# The interpreter the venv is made from: whatever `python3` is on PATH (a pyenv shim is fine).
PYTHON ?= python3
VENV   ?= .venv
VPY    := $(VENV)/bin/python
STAMP  := $(VENV)/.stamp
KERNEL := $(VENV)/.kernel-cache

SEQUENCE ?=
MODEL    ?=
ARGS     ?=

.PHONY: help venv test fuzz rig bench bench-smoke clean distclean

help:
	@echo "make rig SEQUENCE=lateral.yaml [MODEL=...] [ARGS=...]  run the rig on a test sequence"
	@echo "make test          run the whole test suite (what CI runs)"
	@echo "make fuzz          random property-based fuzzing of the loaders and curves (10x the examples)"
	@echo "make venv          create/update .venv from requirements.txt and compile the solver kernel (skipped when current)"
	@echo "                   PYTHON=python3.12 VENV=.venv-3.12: another interpreter, its own venv (also for make test)"
	@echo "make bench         run the benchmarks;  make bench-smoke: quick benchmark run"
	@echo "make clean         remove build/test artefacts (keeps .venv and runs/)"
	@echo "make distclean     clean + remove .venv"

venv: $(STAMP) $(KERNEL)

# Re-installs only when requirements.txt, setup.py or setup.cfg changed since the last install.
# The editable install (--no-deps: requirements.txt already pinned everything) puts the console
# scripts rig, replay and virtual-kc in .venv/bin; they import the code of this checkout, so
# source edits need no reinstall. --no-build-isolation: build with the pinned setuptools.
$(STAMP): requirements.txt setup.py setup.cfg
	@if ! $(VPY) -c 'import sys' >/dev/null 2>&1; then \
	  echo "creating $(VENV) with $$(command -v $(PYTHON)) ($$($(PYTHON) --version 2>&1))"; \
	  rm -rf $(VENV) && $(PYTHON) -m venv $(VENV); \
	fi
	$(VPY) -m pip install --disable-pip-version-check -q -r requirements.txt
	$(VPY) -m pip install --disable-pip-version-check -q --no-deps --no-build-isolation -e .
	@for exe in rig replay virtual-kc; do \
	  test -x $(VENV)/bin/$$exe || { echo "make venv: $(VENV)/bin/$$exe was not installed" >&2; exit 1; }; \
	done
	@touch $@

# numba compiles the solver kernel once (~30 s) into virtual_kc/solver/__pycache__, where every
# later run, test and benchmark loads it (~0.3 s); again only when kernel.py, details_kernel.py,
# response_kernel.py or sinks/cdr_kernel.py changed.
$(KERNEL): $(STAMP) virtual_kc/solver/kernel.py virtual_kc/solver/details_kernel.py virtual_kc/solver/response_kernel.py virtual_kc/sinks/cdr_kernel.py
	$(VPY) -m virtual_kc.apps.kernel_cache
	@touch $@

test: venv
	$(VENV)/bin/lint-imports --no-cache
	$(VPY) -m pytest -q tests

# Random property-based fuzzing, ten times the examples of `make test` (which draws the same ones
# every run): finds new loader failures; each one found becomes a plain regression test.
fuzz: venv
	VKC_HYPOTHESIS_PROFILE=explore VKC_FUZZ_SCALE=10 $(VPY) -m pytest -q tests/test_fuzz_loaders.py tests/test_curves.py tests/test_sequences.py

rig: venv
	@test -f virtual_kc/ros/rig.py || { \
	  echo "make rig: virtual_kc/ros/rig.py does not exist yet: the rig node has not been written, nothing to run." >&2; \
	  exit 1; }
	@test -n "$(SEQUENCE)" || { \
	  echo "make rig: say which test sequence to run, e.g. make rig SEQUENCE=lateral.yaml" >&2; \
	  exit 1; }
	$(VENV)/bin/rig --sequence $(SEQUENCE) $(if $(MODEL),--model $(MODEL)) $(ARGS)

bench: venv
	@test -f benchmarks/__main__.py || { \
	  echo "make bench: benchmarks/__main__.py does not exist yet: there are no benchmarks to run." >&2; \
	  exit 1; }
	$(VPY) -m benchmarks $(ARGS)

bench-smoke: venv
	@test -f benchmarks/__main__.py || { \
	  echo "make bench-smoke: benchmarks/__main__.py does not exist yet: there are no benchmarks to run." >&2; \
	  exit 1; }
	$(VPY) -m benchmarks --smoke $(ARGS)

clean:
	rm -rf build/ install/ log/ *.egg-info .pytest_cache .hypothesis
	rm -f $(VENV)/.kernel-cache .venv/.kernel-cache .venv-*/.kernel-cache  # the kernel's cache is in __pycache__
	find . \( -path ./$(VENV) -o -path ./.venv -o -path './.venv-*' \) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)
