# Formation Control, Interactively -- every set-up step lives here.
#   make book   build the book into _build/html
#   make pdf    the whole book as one PDF, _build/pdf/book.pdf (system Chromium)
#   make site   what the deploy publishes: the book with its PDF at _build/html/book.pdf
#   make test   lint + unit/property tests + every notebook (nbval) + book build + browser tests
#   make test-fast  lint + unit/property tests without the slow, notebook and browser tiers
#   make lab    Jupyter Lab with live widgets
#   make app    the chapter-4 notebooks as Voila dashboards on 127.0.0.1 (APP_PORT, default 8866)
#   make browser  the built book and the live notebooks in headless Chromium (Playwright)
#   make warm     compile the simulation kernels now (numba's disk cache)
#   make js       regenerate the in-browser engine (kernel, metric core, scenario rules) from Python
#   make studies-data  recompute chapter 5's precomputed sweeps (formation_lib/studies/data)
#   make test-slow-machine  make test pinned to one core (a machine 2-4x slower)
#   make test-perturbed  the notebook tier and the studies recheck in another numerical
#                 environment (generic numba CPU, empty cache, one BLAS thread, no wide SIMD)
#   make bench-notebooks  time every chapter-5 notebook (5 runs each) and every dashboard
#   make bench-all  every speed figure with its peer, limit and target (issue 13)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
NOTEBOOKS := $(shell find notebooks -name '*.ipynb' -not -path '*/.ipynb_checkpoints/*' | sort)

APP_PORT ?= 8866

.PHONY: all book test test-fast lint unit notebooks book-check lab bench reproduce execute clean help \
	vendor app browser bench-live js js-check warm studies-data test-slow-machine bench-notebooks wheel \
	bench-all test-perturbed tiers-clear pdf site

all: book

# Each tier of make test is timed (and its pytest report kept) for the summary at the end.
TIER = $(PYTHON) tools/tier_summary.py run
JUNIT = --junitxml=_build/tiers/$@.xml

help:
	@sed -n '2,17p' Makefile

$(STAMP): requirements.txt pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-build-isolation --no-deps -e .
	touch $(STAMP)

venv: $(STAMP)

# MathJax, require.js, the widget html-manager, uPlot and axe-core (for the accessibility
# test only), pinned, from the npm registry into book/_static/vendor/ (git-ignored); a no-op
# when already there. See tools/vendor_assets.py.
vendor:
	$(PYTHON) tools/vendor_assets.py

# Compile the simulation kernels once (cached on disk), so no reader's first cell waits for it.
# Timed as a tier: from a fresh clone it is the kernels' first compile, part of make test's
# wall time. Two processes on two cores (the batch kernel's compile in the second).
warm: $(STAMP)
	$(TIER) warm -- $(BIN)/python -m formation_lib warm --jobs $(WARM_JOBS)

book: $(STAMP) vendor warm
	$(BIN)/jupyter-book build . -W -n --keep-going

# One PDF of the book: the single-page build printed by the system Chromium (what Jupyter
# Book's pdfhtml does, without the Chromium download of pyppeteer). See tools/book_pdf.py.
pdf: $(STAMP) vendor warm
	$(BIN)/python tools/book_pdf.py

# The published site: the HTML book with the PDF beside it, so the "download the PDF" link of
# the first page resolves on the deployed site (.github/workflows/pages.yml runs this).
site: book pdf
	cp _build/pdf/book.pdf _build/html/book.pdf

# The book's in-browser engine: book/_static/live/engine/{laws,kernel,metrics}.gen.mjs are
# translated from formation_lib/_laws.py, _kernel.py and _metric_core.py by tools/jsgen.py,
# scenario.gen.mjs holds the scenario rules of formation_lib/_rules.py as data,
# {checks,rules}.gen.mjs the plain-Python checks of _checks.py and _rules.py (tools/pyjs.py),
# and live/ziggurat.gen.mjs numpy's normal tables (tools/ziggurat_js.py) (committed; the
# unit tests check they are fresh).
js: $(STAMP)
	$(BIN)/python tools/jsgen.py
	$(BIN)/python tools/ziggurat_js.py

js-check: $(STAMP)
	$(BIN)/python tools/jsgen.py --check
	$(BIN)/python tools/ziggurat_js.py --check

lint: $(STAMP)
	$(TIER) lint -- $(BIN)/ruff check formation_lib tests benchmarks tools book/_ext

# The unit and browser tiers run on every core the process may use (pytest-xdist, one
# worker per core in the process's CPU affinity: one under ``taskset -c 0``). A module's
# tests stay on one worker (its fixtures are built once); in the browser tier, so do each
# Voila dashboard's (they share its page). The notebooks run one at a time: under xdist nbval
# took 2.5x longer on two cores (5.1 min against 2.0), for a reason not yet found. The
# kernels are compiled (warm) before the workers start, so that they load them, not each
# compile them.
CORES := $(shell $(PYTHON) -c "import os; print(len(os.sched_getaffinity(0)))")
XDIST := -n $(CORES)
WARM_JOBS := $(shell [ $(CORES) -ge 2 ] && echo 2 || echo 1)
unit: $(STAMP) warm
	$(TIER) unit -- $(BIN)/python -m pytest tests -q --ignore=tests/browser \
	  --ignore=tests/test_wheel.py $(XDIST) --dist loadscope $(JUNIT)

# The package as a user installs it: sdist and wheel built, installed into a fresh venv with
# the core dependencies only, run from outside the checkout (tests/test_wheel.py). Its own
# tier: it runs one long test (pip), which would hold one unit worker for minutes.
wheel: $(STAMP)
	$(TIER) wheel -- $(BIN)/python -m pytest tests/test_wheel.py -q $(JUNIT)

# The everyday loop: everything but the slow, notebook and browser tiers (markers in
# pyproject.toml); the compiled kernels are warmed first, as for the unit tier.
test-fast: lint warm
	$(BIN)/python -m pytest tests -q --ignore=tests/browser -m "not slow and not notebooks and not browser" \
	  $(XDIST) --dist loadscope

# Stored outputs are compared by the numeric rule of tools/nbval_tolerance.py (README,
# "Comparing notebook outputs"), never digit for digit.
notebooks: $(STAMP)
	$(TIER) notebooks -- $(BIN)/python -m pytest --nbval --nbval-sanitize-with nbval_sanitize.cfg \
	  --nbval-current-env -p no:randomly -q notebooks $(JUNIT)

book-check: $(STAMP) vendor
	rm -rf _build/html
	$(TIER) book -- $(BIN)/jupyter-book build . -W -n --keep-going

# Needs a built book (make book / book-check) and Debian's chromium; skips without chromium
# unless CI=true.
browser: $(STAMP) vendor
	$(TIER) browser -- $(BIN)/python -m pytest tests/browser -q $(XDIST) --dist loadgroup $(JUNIT)

tiers-clear:
	rm -rf _build/tiers

# The tiers in turn, except three that keep one core busy each (nbval runs one notebook at a
# time, the wheel tier one pip and one venv, the book build one Sphinx process): those run
# side by side (output kept per tier, -O), after the unit tier and before the browser tier
# (which needs the built book). The last lines are every tier's time, counts and skip
# reasons, and the wall time of them all.
test: tiers-clear lint unit
	$(MAKE) --no-print-directory -j3 -Otarget wheel notebooks book-check
	$(MAKE) --no-print-directory browser
	$(PYTHON) tools/tier_summary.py report

# The nearest we get, on one machine, to a machine of another CPU type: numba compiles for
# a generic x86-64 (no AVX, so other vectorisation and summation orders) into an empty
# cache, BLAS and numba run one thread, and numpy's dispatched SIMD paths (AVX2, AVX-512:
# whatever this CPU enables) are switched off. OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE stay
# as the machine has them (some processors need them). The notebook tier and the studies
# recheck must pass unchanged.
NPY_DISPATCHED = $(shell $(BIN)/python -c "from numpy._core._multiarray_umath import \
  __cpu_dispatch__ as d, __cpu_features__ as f; print(' '.join(x for x in d if f.get(x)))" \
  2>/dev/null)
test-perturbed: $(STAMP)
	cache=$$(mktemp -d) && trap 'rm -rf "$$cache"' EXIT && \
	  NUMBA_CPU_NAME=generic NUMBA_CACHE_DIR="$$cache" NUMBA_NUM_THREADS=1 \
	  OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 \
	  NPY_DISABLE_CPU_FEATURES="$(NPY_DISPATCHED)" \
	  $(TIER) perturbed-unit -- $(BIN)/python -m pytest -q -p no:randomly \
	    tests/test_precomputed.py tests/test_nbval_tolerance.py --junitxml=_build/tiers/perturbed-unit.xml && \
	  NUMBA_CPU_NAME=generic NUMBA_CACHE_DIR="$$cache" NUMBA_NUM_THREADS=1 \
	  OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 \
	  NPY_DISABLE_CPU_FEATURES="$(NPY_DISPATCHED)" \
	  $(TIER) perturbed-nb -- $(BIN)/python -m pytest --nbval --nbval-sanitize-with nbval_sanitize.cfg \
	    --nbval-current-env -p no:randomly -q notebooks --junitxml=_build/tiers/perturbed-nb.xml
	$(PYTHON) tools/tier_summary.py report

# The whole suite on one core: what a machine 2-4x slower sees. No verdict may change (the
# browser tests calibrate their timeouts at the start of the run).
test-slow-machine:
	taskset -c 0 $(MAKE) test

# Chapter 5's heavy sweeps (Monte Carlo, tuning) into formation_lib/studies/data/*.npz,
# each with the digest of the code and parameters it came from; a unit test fails when one
# is stale. Only stale files are recomputed (FORCE=1: all).
studies-data: $(STAMP)
	$(BIN)/python -m formation_lib.studies.precomputed $(if $(FORCE),--force)

# Every chapter-5 notebook five times in a row through nbclient (a stall shows as STALL),
# then every dashboard's time to its first control in Voilà and Chromium.
bench-notebooks: $(STAMP)
	$(BIN)/python benchmarks/bench_notebooks.py --repeat 5
	$(BIN)/python benchmarks/bench_dashboards.py

lab: $(STAMP) warm
	$(BIN)/jupyter lab notebooks

# Voila with the offline "lab" template (tools/jupyter/voila/templates/offline); the landing
# page (the classic, server-rendered list) lists the notebooks, the chapter-4 dashboards are
# notebooks/ch4-*.ipynb. Progressive rendering: each cell's output shows once that cell has
# run, so a panel appears before the cells after it have run (a chapter-4 dashboard's first
# control: 7-8 s instead of 11-12 s, benchmarks/bench_dashboards.py).
app: $(STAMP) warm
	@echo "Chapter-4 dashboards:"; for nb in $(wildcard notebooks/ch4*.ipynb); do \
	  echo "  http://127.0.0.1:$(APP_PORT)/voila/render/$$(basename $$nb)"; done
	JUPYTER_PATH=$(CURDIR)/tools/jupyter$${JUPYTER_PATH:+:$$JUPYTER_PATH} \
	  $(BIN)/voila --no-browser --Voila.ip=127.0.0.1 --port=$(APP_PORT) \
	  --template=offline --classic_tree=True --Voila.root_dir=notebooks \
	  --VoilaConfiguration.progressive_rendering=True

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_core.py

# Every speed figure of issue 13 with its peer or limit and its target, one after another:
# the lean loop, solve_ivp, python-control (installed into benchmarks/.peers, never a
# dependency of the book), the cold start, batches, cost per robot-step, Jupyter sliders.
# Every benchmark in turn, then one table of the speed targets (benchmarks/_summary.py).
bench-all: $(STAMP)
	mkdir -p _build && rm -f _build/bench-summary.jsonl
	export FL_BENCH_SUMMARY=_build/bench-summary.jsonl && \
	  $(BIN)/python benchmarks/lean_rk4.py && \
	  $(BIN)/python benchmarks/bench_core.py && \
	  $(BIN)/python benchmarks/bench_peers.py && \
	  $(BIN)/python benchmarks/bench_speed.py && \
	  $(BIN)/python benchmarks/bench_scaling.py && \
	  $(BIN)/python benchmarks/bench_slider.py
	$(BIN)/python benchmarks/_summary.py _build/bench-summary.jsonl

# The live panels in headless Chromium: engine time, slider -> redrawn figures, uPlot vs canvas.
bench-live: $(STAMP) vendor
	$(BIN)/python benchmarks/bench_live_panels.py

reproduce: $(STAMP)
	$(BIN)/python -m formation_lib reproduce --out reproduce-out

# Re-execute every notebook in place so its stored outputs (compared by nbval) are fresh.
execute: $(STAMP)
	for nb in $(NOTEBOOKS); do \
	  $(BIN)/jupyter nbconvert --to notebook --execute --inplace \
	    --ExecutePreprocessor.timeout=600 "$$nb" || exit 1; done

clean:
	rm -rf _build .pytest_cache .hypothesis
