# fingersim: `make demo` and `make test` do all the set-up on a fresh machine.
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
OUT    ?= results

.PHONY: demo test validate bench bench-fe bench-sweep clean

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q -e '.[test]' 2>&1 | grep -v 'is ignored: it is neither' || true
	$(PY) -c 'import fingersim, numba, h5py'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/fingersim demo --out $(OUT)

test: $(STAMP)
	$(PY) -m pytest -q

validate: $(STAMP)
	$(PY) -m pytest -q -m validate

bench: $(STAMP)
	$(PY) benchmarks/lumped_step.py
	$(PY) benchmarks/fit_material.py

bench-fe: $(STAMP)
	$(PY) benchmarks/fe_creep.py
	$(PY) benchmarks/fe_slide.py

bench-sweep: $(STAMP)
	$(PY) benchmarks/sweep_scaling.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
