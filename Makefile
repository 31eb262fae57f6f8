# follower: two-command quickstart (`make demo`, `make test`) plus benchmarks.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test bench lint clean venv

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	@touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/follower run scenes/thesis_park.yaml --duration 30 \
	    --record out/demo --html out/demo/replay.html
	@echo "Recording: out/demo/recording.npz  metrics: out/demo/metrics.json"
	@echo "Replay:    open out/demo/replay.html in a browser"

test: $(STAMP)
	$(PY) -m pytest -q

# bench_sweep starts Ray: in a loopback-only network namespace where that works (DESIGN.md).
bench: $(STAMP)
	@for b in benchmarks/bench_*.py; do echo "== $$b"; \
	  if [ $$b = benchmarks/bench_sweep.py ] && unshare -n true 2>/dev/null; then \
	    unshare -n sh -c "ip link set lo up && $(PY) $$b" || exit 1; \
	  else $(PY) $$b || exit 1; fi; done

lint: $(STAMP)
	$(VENV)/bin/ruff check follower diagrams tests benchmarks

clean:
	rm -rf out .pytest_cache
