# Two entry points for a fresh machine: `make demo` and `make test`.
# Each creates the virtual environment it needs in .venv.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= results

.PHONY: demo test fuzz lint bench docs clean

$(BIN)/python:
	@echo "creating the virtual environment $(VENV) and upgrading pip ..."
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(VENV)/.demo-installed: pyproject.toml | $(BIN)/python
	@echo "installing quadtraj with numpy, scipy, PyYAML, matplotlib and Pillow into $(VENV)"
	@echo "(once; about a minute) ..."
	$(BIN)/python -m pip install -q -e '.[plot]'
	touch $@

$(VENV)/.test-installed: pyproject.toml | $(BIN)/python
	@echo "installing quadtraj and its test tools (pytest, hypothesis, clarabel, mpmath, cflib,"
	@echo "rosbags, ruff, mypy) into $(VENV) (once; a minute or two) ..."
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@

$(VENV)/.bench-installed: pyproject.toml | $(BIN)/python
	@echo "installing quadtraj and the benchmark peers (minsnap-trajectories, RotorPy,"
	@echo "spline-trajectory) into $(VENV) ..."
	$(BIN)/python -m pip install -q -e '.[plot,bench]'
	touch $@

demo: $(VENV)/.demo-installed
	@echo "running the paper's experiments into $(OUT)/ ..."
	MPLBACKEND=Agg $(BIN)/quadtraj reproduce --out $(OUT)

test: $(VENV)/.test-installed
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/ruff format --check src tests benchmarks examples
	$(BIN)/mypy --config-file pyproject.toml
	MPLBACKEND=Agg $(BIN)/python -m pytest -q -n 2 --ignore=$(BROWSER_TESTS)
	MPLBACKEND=Agg $(BIN)/python -m pytest -q $(BROWSER_TESTS)

# the browser tests run on their own, after the others: the page renders in software, and
# beside the rest of the suite on two cores its frames came too late for their timeouts
BROWSER_TESTS = tests/editor/test_editor_browser.py

# the fuzz suite with many random (not derandomised) examples per property; minutes to hours
FUZZ_EXAMPLES ?= 5000
fuzz: $(VENV)/.test-installed
	QUADTRAJ_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) MPLBACKEND=Agg $(BIN)/python -m pytest -q -n 2 tests/test_fuzz.py

lint: $(VENV)/.test-installed
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/ruff format --check src tests benchmarks examples
	$(BIN)/mypy --config-file pyproject.toml

# the docs need quadtraj importable (installed by any target above; else installed here) and
# the tools of the `docs` extra, installed alone so that the compiled core is not rebuilt
DOCS_REQUIREMENTS = $(BIN)/python -c 'import tomllib; print(" ".join(tomllib.load(open("pyproject.toml", "rb"))["project"]["optional-dependencies"]["docs"]))'
$(VENV)/.docs-installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -c "import quadtraj" 2>/dev/null || $(BIN)/python -m pip install -q -e '.[plot]'
	@echo "installing Sphinx, numpydoc, the PyData theme and sphinx-gallery into $(VENV) ..."
	$(BIN)/python -m pip install -q $$($(DOCS_REQUIREMENTS))
	touch $@

# the API reference and the examples gallery, warnings as errors, into docs/_build/html
docs: $(VENV)/.docs-installed
	MPLBACKEND=Agg $(BIN)/sphinx-build -W --keep-going -b html -q docs docs/_build/html

bench: $(VENV)/.bench-installed
	$(BIN)/python benchmarks/bench_plan.py --threads 1

clean:
	rm -rf $(VENV) $(OUT) docs/_build docs/generated docs/auto_examples docs/api.rst
