# The two commands of the quickstart: `make demo` and `make test`.
# Everything they need (virtual environment, pip packages, Debian packages) is installed here.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: demo test lint bench deps clean

# setup.py and the C sources: the native explorer (semantics/native/) is built by the install.
$(STAMP): pyproject.toml setup.py $(wildcard semantics/native/*.[ch])
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "Python >= 3.11 is needed"'
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev,sim,dist,lsp]'
	@touch $(STAMP)

deps: $(STAMP) system-deps

# Debian packages: SPIN (cross-check of the verifier), EGL/OSMesa for headless MuJoCo, iproute2,
# Graphviz (`dot`: the LTS pictures of --svg/--png), Chromium (headless: the `dca studio` browser test).
.PHONY: system-deps
system-deps:
	@missing=""; \
	command -v spin >/dev/null || missing="$$missing spin"; \
	command -v ip >/dev/null || missing="$$missing iproute2"; \
	command -v dot >/dev/null || missing="$$missing graphviz"; \
	command -v chromium >/dev/null || missing="$$missing chromium"; \
	ldconfig -p | grep -q libEGL.so.1 || missing="$$missing libegl1 libgl1 libgles2"; \
	ldconfig -p | grep -q libOSMesa || missing="$$missing libosmesa6"; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null) \
	  || { echo "could not install:$$missing (run as root, or install them yourself)"; exit 1; }; \
	fi

demo: deps
	$(BIN)/python -m examples.demo

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

# Every folder of tests/ (tests/conftest.py fails the run if one is not collected), each test
# under pytest-timeout's limit ([tool.pytest.ini_options]); the 15 slowest are listed.
test: deps lint
	$(BIN)/python -m pytest -q -n 2 --durations=15 tests

bench: deps
	$(BIN)/python -m benchmarks.run_all

clean:
	rm -rf $(VENV) out report .mypy_cache .ruff_cache .pytest_cache
