# Two commands do all the set-up on a fresh machine (Debian, Python 3.11):
#   make report   create .venv, install the project with the report extra, write the report
#   make test     create .venv if missing, install the test extra, run the whole test suite
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
JOBS ?= 2

.PHONY: report test bench soak soak-pair soak-spring clean arm-toolchain

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

# one stamp per extra: each target installs what it needs, reinstalled when pyproject.toml changes
$(VENV)/.installed-%: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[$*]'
	touch $@

report: $(VENV)/.installed-report
	$(BIN)/tsa-topp report --out report

# the cross-compiler of the firmware test (the float C export built for a Cortex-M7), from Debian's
# packages when missing (CI runs as root on a fresh Debian); where it cannot be installed the firmware
# test fails with one line saying so, so this step does not stop the suite
ARM_PACKAGES := gcc-arm-none-eabi libnewlib-arm-none-eabi
# apt needs root: as another user, through sudo
SUDO := $(if $(filter 0,$(shell id -u)),,sudo)

arm-toolchain:
	@command -v arm-none-eabi-gcc >/dev/null 2>&1 || { $(SUDO) apt-get update -qq && \
		DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq $(ARM_PACKAGES); } \
		|| echo "make: could not install $(ARM_PACKAGES) with apt-get (the firmware test will say so)"

# --dist loadgroup: tests marked xdist_group(name) share one worker (the wheel is built once)
test: $(VENV)/.installed-test arm-toolchain
	$(BIN)/python -m pytest -q -n $(JOBS) --dist loadgroup tests

bench: $(VENV)/.installed-test arm-toolchain
	$(BIN)/python benchmarks/run_all.py

# the long run of the planner contract: 2,000 random problems per planner (~30 min on 2 cores);
# TSA_TOPP_SCHEDULER=tcp://HOST:PORT runs it (and soak-pair) on a Dask cluster; after a crash,
# `python -m tests.soak ... --out soak.json --resume` goes on from its journal (docs/cluster.md)
soak: $(VENV)/.installed-test
	$(BIN)/python -m tests.soak --problems 2000 --workers $(JOBS) --out soak.json

# the pair's planner contract over its problem space: 500 random pair problems per pair planner
soak-pair: $(VENV)/.installed-test
	$(BIN)/python -m tests.pair_soak --problems 500 --workers $(JOBS) --out pair_soak.json

# the planner contract over random spring-return devices (tsa_topp.devices.spring_return): 300 problems
soak-spring: $(VENV)/.installed-test
	$(BIN)/python -m tests.spring_soak --problems 300 --workers $(JOBS) --out spring_soak.json

clean:
	rm -rf $(VENV) report .pytest_cache
