# uavplan - every target creates or reuses the local virtual environment itself.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
# extras the test-suite exercises (heavier optional ones skip with a reason when absent)
TEST_EXTRAS ?= test,geo,viewer,dask,mission
STAMP  := $(VENV)/.installed-$(shell echo "$(TEST_EXTRAS)" | tr ',' '-')

.PHONY: demo test bench venv clean

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check --upgrade pip
	$(PY) -m pip install -q --disable-pip-version-check -e ".[$(TEST_EXTRAS)]"
	@rm -f $(VENV)/.installed-*
	@touch $@

venv: $(STAMP)

## the main job: the paper's experiments and report, on the built-in default (30 runs)
demo: $(STAMP)
	$(VENV)/bin/uavplan reproduce --out demo_out

## the test-suite
test: $(STAMP)
	$(PY) -m pytest -q

## speed benchmarks (medians and spreads, side by side in one run)
bench: $(STAMP)
	$(PY) benchmarks/bench_core.py

clean:
	rm -rf $(VENV) demo_out .pytest_cache build src/*.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
