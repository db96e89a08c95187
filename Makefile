# Two commands set everything up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
# torch==2.13.0 first: it is a CPU wheel available offline; a bare `torch` would pull a CUDA build.
TORCH := torch==2.13.0
SEGPROMP_DATA ?= $(abspath ../shared/data)
export SEGPROMP_DATA

.PHONY: demo test bench docs clean

$(VENV)/.base: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q $(TORCH)
	$(PY) -m pip install -q -e ".[deep,plot,data,sim]"
	touch $@

$(VENV)/.test: $(VENV)/.base
	$(PY) -m pip install -q -e ".[deep,plot,data,sim,ros,batch,docs,test]"
	touch $@

# The peers (claspy pins numba < 0.62, which caps numpy) get their own environment, so that the
# test environment stays the one CI builds.
BENCH_VENV ?= .venv-bench
BENCH_ARGS ?=
$(BENCH_VENV)/.bench: pyproject.toml
	$(PYTHON) -m venv $(BENCH_VENV)
	$(BENCH_VENV)/bin/python -m pip install -q $(TORCH)
	$(BENCH_VENV)/bin/python -m pip install -q -e ".[deep,plot,data,sim,ros,batch,bench]"
	touch $@

demo: $(VENV)/.base
	$(VENV)/bin/segpromp demo --out results/demo

test: $(VENV)/.test
	$(PY) -m pytest -q

bench: $(BENCH_VENV)/.bench
	$(BENCH_VENV)/bin/python benchmarks/run_all.py --out results/bench $(BENCH_ARGS)

# The site, offline, warnings as errors: a broken reference or a bad docstring fails the build.
# The gallery runs every example; DOCS_QUICK=1 skips running it.
docs: $(VENV)/.test
	rm -rf docs/_build docs/generated docs/auto_examples
	SEGPROMP_DOCS_QUICK=$(DOCS_QUICK) $(PY) -m sphinx -W --keep-going -b html -q docs docs/_build/html
	@echo "wrote docs/_build/html/index.html"

clean:
	rm -rf $(VENV) $(BENCH_VENV) results
