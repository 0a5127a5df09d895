# One-command entry points. Each target creates .venv when missing and installs the package.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= out

.PHONY: demo test lint urdf docs-figures schema-doc bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	$(BIN)/python -m flapwing_pin.sim.compiled
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/flapwing demo --out $(OUT)

test: $(STAMP)
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check flapwing_pin scripts tests benchmarks

urdf: $(STAMP)
	$(BIN)/python scripts/build_urdf.py

docs-figures: $(STAMP)
	$(BIN)/python scripts/make_doc_figures.py

schema-doc: $(STAMP)
	$(BIN)/python scripts/make_schema_doc.py

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_sim.py

clean:
	rm -rf $(VENV) $(OUT) build *.egg-info
