# Two commands do all the set-up (see README.md):
#   make reproduce   create .venv, install lqverify, run the paper's experiments
#   make test        create .venv, install lqverify with test extras, run the tests
PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= reproduce-out

.PHONY: reproduce test lint bench mutation install install-test clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# Stamps re-run the install when pyproject.toml changes.
$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@ $(VENV)/.installed

install: $(VENV)/.installed
install-test: $(VENV)/.installed-test

# Replaces the previous output in $(OUT): running it is the request.
reproduce: $(VENV)/.installed
	$(BIN)/lqverify solve case1
	$(BIN)/lqverify solve case2
	$(BIN)/lqverify reproduce --out $(OUT) --force

# pytest-xdist on every core (PYTEST_N=0 runs serially); the ci hypothesis
# profile is derandomized, so the examples are the same either way.
PYTEST_N ?= auto
# The heavy tests (time and memory bounds of the checker) run after, alone.
# The house rules first ([tool.ruff] in pyproject.toml), so that a
# contributor sees them fail before CI does.
test: lint
	$(BIN)/python -m pytest -q -n $(PYTEST_N) -m "not heavy" --doctest-modules lqverify tests property_tests
	$(BIN)/python -m pytest -q -m heavy tests/test_certificate_hard_cases.py

lint: $(VENV)/.installed-test
	$(BIN)/python -m ruff check lqverify
	$(BIN)/python -m mypy

# Times lqverify against scipy / python-control in one process and writes
# docs/performance.md (benchmarks are not tests; see benchmarks/run.py).
bench: $(VENV)/.installed
	$(BIN)/python benchmarks/run.py

# Mutation testing of the mathematical core ([tool.mutmut] in pyproject.toml),
# scored per suite: property_tests/ alone, then tests/ on what it left; each
# in a clean clone under mutants-work/ (resumable: a rerun re-tests only what
# changed).  Writes docs/mutation.md and the section of docs/theorem-checks.md.
# Not part of `make test`.
$(VENV)/.installed-mutation: pyproject.toml | $(VENV)/.installed-test
	$(BIN)/python -m pip install --quiet -e '.[mutation]'
	touch $@
# MUTATION_BUDGET: seconds of each mutant's fastest tests (0: all of them;
# a kill is exact either way, a survivor is one within the budget).
MUTATION_BUDGET ?= 2
mutation: $(VENV)/.installed-mutation
	$(BIN)/python tools/mutation.py run property --budget $(MUTATION_BUDGET)
	$(BIN)/python tools/mutation.py run tests --budget $(MUTATION_BUDGET)
	$(BIN)/python tools/mutation.py table

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .hypothesis mutants mutants-work
