# The two commands of the README:
#   make run   set up, build the FMUs and run the main job: the paper's dive maneuver at
#              (alpha_crit, sigma_ref) = (-2, 6) deg in Dryden turbulence (summary, plots)
#   make test  set up and run the whole test suite (what CI runs)
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup run test lint clean

$(STAMP): pyproject.toml
	@missing=""; \
	command -v valgrind >/dev/null || missing="valgrind"; \
	dpkg -s libtbb12 >/dev/null 2>&1 || missing="$$missing libtbb12"; \
	[ -z "$$missing" ] || (apt-get update -qq && apt-get install -y -qq $$missing)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,campaign]"
	touch $(STAMP)

setup: $(STAMP)

run: $(STAMP)
	$(BIN)/kitecosim build
	$(BIN)/kitecosim dive --alpha-crit-deg -2 --sigma-ref-deg 6 --mu-pct 11 --seed 1 --out results/dive

test: $(STAMP)
	$(BIN)/kitecosim build
	$(BIN)/ruff check orchestrator tests bench models
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check orchestrator tests bench models

clean:
	rm -rf build fmus results
