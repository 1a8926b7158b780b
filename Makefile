# Two commands for a reader: `make book` renders the book, `make test` runs every test.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: book test unit notebooks benchmarks browser clean experiments experiment

$(STAMP): requirements.txt pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $(STAMP)

## book: set up .venv if needed and render the book to _build/html (full budget)
book: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/jupyter-book build . -W --keep-going

## Seconds any one unit test may take (pytest-timeout). Each notebook is one test with its
## own limit, three times its recorded fast-budget time (tests/conftest.py,
## NOTEBOOK_SECONDS), so a hung kernel fails in minutes with the notebook's name; the
## per-cell limit only backs that up. `--durations` prints the slowest tests of every run,
## to refresh those times.
TEST_TIMEOUT ?= 300
CELL_TIMEOUT ?= 1800

## test: unit tests, then every notebook through nbmake in the fast budget
test: $(STAMP)
	PORTDOCK_FAST=1 OMP_NUM_THREADS=1 $(BIN)/python -m pytest tests book --nbmake \
		--nbmake-timeout=$(CELL_TIMEOUT) --timeout=$(TEST_TIMEOUT) --durations=12 -q

unit: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest tests --timeout=$(TEST_TIMEOUT) -q

## browser: every page of the rendered book in headless Chromium (Debian's package
## `chromium`, never a browser of Playwright's own), online and with the network blocked:
## no console error, no failed or external request, images shown, formulas typeset, no
## traceback, nothing wider than the column, prev/next links, animations that step,
## precomputed controls (chapter 6's eq. (7) explorer, chapter 9's lab) that redraw for every setting,
## click-to-enlarge. Screenshots go to
## _build/browser/. It tests the html folder HTML (or PORTDOCK_HTML; default _build/html:
## run `make book` first), e.g. `make browser HTML=elsewhere/_build/html`.
HTML ?= $(if $(PORTDOCK_HTML),$(PORTDOCK_HTML),_build/html)
BROWSER_STAMP := $(VENV)/.installed-browser
BROWSER_TIMEOUT ?= 300

$(BROWSER_STAMP): $(STAMP) requirements-browser.txt
	$(BIN)/python -m pip install --quiet -r requirements-browser.txt
	touch $(BROWSER_STAMP)

browser: $(BROWSER_STAMP)
	PORTDOCK_BROWSER=1 PORTDOCK_HTML="$(HTML)" $(BIN)/python -m pytest tests/browser \
		--confcutdir=tests/browser \
		-p no:cacheprovider --timeout=$(BROWSER_TIMEOUT) -q -s

benchmarks: $(STAMP)
	$(BIN)/python benchmarks/env_throughput.py
	$(BIN)/python benchmarks/replay.py

## experiments: every experiment file in results/ (Fig. 3 from the reward alone, the labelled chart_q
## condition, eq. (7), PBT with an oracle's ranking, the unseen ports), recomputed from scratch one after
## another; about two hours on 1 core (each file records its seconds, CPU seconds and load).
## Run `make -j2 experiments` to use both cores (their seconds then overlap, as the files record).
EXPERIMENT := OMP_NUM_THREADS=1 $(BIN)/python benchmarks/paper_experiment.py --checkpoint-every 50000 --no-progress --fresh
EXPERIMENT_FILES := results/paper_experiment.json results/help_chart_q.json results/eq7.json \
	results/pbt_exact.json results/unseen_ports.json
experiments: $(EXPERIMENT_FILES)
## experiment: the paper's convergence experiment in both conditions (the reward alone; the labelled
## chart_q help): `make -j2 experiment` runs them side by side, about 45 min on 2 cores (45 and 17 CPU
## minutes); one after another, about an hour.
experiment: results/paper_experiment.json results/help_chart_q.json
results/paper_experiment.json: $(STAMP)
	$(EXPERIMENT) --seeds 20 --populations 10 --budget 400000
results/help_chart_q.json: $(STAMP)
	$(EXPERIMENT) --seeds 20 --populations 10 --potential chart_q --budget 150000 --out $@
results/eq7.json: $(STAMP)
	$(EXPERIMENT) --seeds 10 --arms ddqn_per --epsilon paper --budget 400000 --out $@
results/pbt_exact.json: $(STAMP)
	$(EXPERIMENT) --arms improved --populations 3 --ranking exact --budget 400000 --out $@
results/unseen_ports.json: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python benchmarks/unseen_ports.py --fresh
.PHONY: $(EXPERIMENT_FILES)

## clean: the rendered book, the cache of trained agents (PORTDOCK_CACHE) and the live experiment
clean:
	rm -rf _build "$${PORTDOCK_CACHE:-.cache/portdock}" book/.live_experiment.json
