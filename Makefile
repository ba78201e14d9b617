# Set-up, main job and tests. `make run` and `make test` both install what is missing first:
# the Debian packages of envs/debian-packages.txt and a virtualenv from envs/requirements.lock.
SHELL := /bin/bash
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
STAMP := $(VENV)/.hcsflow-installed
CORES ?= 2

.PHONY: setup system-packages venv run test test-all lint clean

setup: system-packages venv

system-packages:
	@bash scripts/install_system_packages.sh

venv: $(STAMP)

$(STAMP): envs/requirements.lock pyproject.toml
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	@echo "installing the pinned Python packages into $(VENV) (log: $(VENV)/pip-install.log)"
	@$(VENV)/bin/python -m pip install -q --disable-pip-version-check -r envs/requirements.lock \
		-e . --no-deps > $(VENV)/pip-install.log 2>&1 || { tail -30 $(VENV)/pip-install.log; exit 1; }
	@touch $(STAMP)

run: setup
	$(VENV)/bin/snakemake --cores $(CORES)
	$(VENV)/bin/snakemake --cores $(CORES) --report results/report.html

test: setup
	$(VENV)/bin/python -m pytest

test-all: setup
	$(VENV)/bin/python -m pytest -m ""

lint: venv
	$(VENV)/bin/ruff check .

clean:
	rm -rf results logs benchmarks .snakemake
