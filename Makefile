# The README's two commands: `make run` and `make test`. Each creates .venv on first use.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test test-slow test-browser bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(PY) -m inrjax $(ARGS)

test: $(STAMP)
	JAX_PLATFORMS=cpu $(PY) -m pytest -n 2 --durations=25 $(PYTEST_ARGS)

test-slow: $(STAMP)
	JAX_PLATFORMS=cpu $(PY) -m pytest -m slow $(PYTEST_ARGS)

# The report in a real browser: Debian's Chromium (apt, as root) and Playwright's Python API.
test-browser: $(STAMP)
	command -v chromium >/dev/null || (apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium)
	$(PY) -m pip install -q -e '.[browser]'
	JAX_PLATFORMS=cpu $(PY) -m pytest -m slow tests/test_report_browser.py $(PYTEST_ARGS)

bench: $(STAMP)
	$(PY) bench/fit_throughput.py

clean:
	rm -rf $(VENV) outputs multirun .pytest_cache
