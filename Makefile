# Two commands for a reader: `make book` renders the book, `make test` runs every test.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: book test unit notebooks benchmarks clean

$(STAMP): requirements.txt pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $(STAMP)

## book: set up .venv if needed and render the book to _build/html (full budget)
book: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/jupyter-book build . -W --keep-going

## test: unit tests, then every notebook through nbmake in the fast budget
test: $(STAMP)
	PORTDOCK_FAST=1 OMP_NUM_THREADS=1 $(BIN)/python -m pytest tests book --nbmake --nbmake-timeout=600 -q

unit: $(STAMP)
	$(BIN)/python -m pytest tests -q

benchmarks: $(STAMP)
	$(BIN)/python benchmarks/env_throughput.py
	$(BIN)/python benchmarks/replay.py

clean:
	rm -rf _build
