# Two commands do all the set-up on a fresh machine (Debian, Python 3.11):
#   make report   create .venv, install the project, run its main job
#   make test     create .venv if missing, run the whole test suite
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
JOBS ?= 2

.PHONY: report test bench soak clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -e '.[test]'
	touch $(STAMP)

report: $(STAMP)
	$(BIN)/tsa-topp report --out report

test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(JOBS) tests

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py

# the long run of the planner contract: 2,000 random problems per planner (~30 min on 2 cores)
soak: $(STAMP)
	$(BIN)/python -m tests.soak --problems 2000 --workers $(JOBS) --out soak.json

clean:
	rm -rf $(VENV) report .pytest_cache
