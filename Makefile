# hexswarm -- build / reproduce / test entry points.  GNU make >= 4.
#
#   make help        list the targets below (parsed from the `## ` comments)
#
# Everything runs inside a project-local virtualenv ($(VENV)) that is created
# on demand from requirements.lock, so a fresh clone only needs python3 + PyPI.

PYTHON ?= python3
VENV = .venv
BIN = $(VENV)/bin

SHELL := bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help
.DELETE_ON_ERROR:
MAKEFLAGS += --no-builtin-rules

STAMP := $(VENV)/.installed

# Prefer the venv's Jupyter data dirs (kernelspecs) over ~/.local/share/jupyter,
# so `-k python3` always means "the venv's ipykernel" (see tools/check_kernel.py).
export JUPYTER_PREFER_ENV_PATH := 1

# Matplotlib backends:
#  * unit tests (pytest tests/): Agg -- headless, no display needed.
#  * kernels started by papermill / nbval: the ipykernel *inline* backend.  It
#    is headless too, but unlike Agg it embeds figures in the executed
#    notebook (with MPLBACKEND=Agg in a kernel, plt.show() emits nothing and
#    the executed notebooks / HTML exports would carry no figures).  We set it
#    explicitly so an MPLBACKEND inherited from the caller's shell cannot leak
#    into the kernels.
TEST_ENV   := MPLBACKEND=Agg
KERNEL_ENV := MPLBACKEND=module://matplotlib_inline.backend_inline HEXLIB_PROGRESS=0 HEXLIB_HEADLESS=1

PAPERMILL_OPTS ?=
PYTEST_OPTS ?=

# ---------------------------------------------------------------------------
# Notebooks: discovered by glob, executed in lexical (= NN_) order.
NOTEBOOKS := $(sort $(wildcard notebooks/[0-9][0-9]_*.ipynb))
EXECUTED  := $(patsubst notebooks/%.ipynb,build/notebooks/%.ipynb,$(NOTEBOOKS))
HTML      := $(patsubst notebooks/%.ipynb,build/html/%.html,$(NOTEBOOKS))

# Library sources: any change re-executes the notebooks.  (A deleted file does
# not bump the stamp; `make clean` if you only removed modules.)
SRC_FILES := $(sort $(shell find hexlib -type f \( -name '*.py' -o -name '*.toml' \) 2>/dev/null) \
                    $(wildcard data/*.toml))
SRC_STAMP := build/.hexlib-src.stamp

# ---------------------------------------------------------------------------
.PHONY: help venv lock verify test-unit lint reproduce publish test test-slow golden bench lab clean atlas calibration citation claims book dist atlas-v2 amendment2

help: ## Show this help
	@echo "Usage: make <target>   (PYTHON=$(PYTHON), venv in $(VENV)/)"
	@echo
	@grep -hE '^[A-Za-z0-9_.-]+:.*## ' $(MAKEFILE_LIST) \
	  | awk 'BEGIN {FS = ":.*## "}; {printf "  %-12s %s\n", $$1, $$2}'

# ---------------------------------------------------------------------------
# Virtualenv.  Re-installed whenever pyproject.toml or requirements.lock changes.  The lock is
# resolved for Python 3.11; another Python installs pyproject's ranges instead, with a warning (the
# environment fingerprint then says "not locked").
# papermill -k python3 / nbval must start the venv's interpreter.  ipykernel
# ships a venv-local kernelspec that does (argv "python" is replaced by the
# launching interpreter); tools/check_kernel.py verifies it, and only if
# something shadows it is a kernelspec installed -- with --sys-prefix, i.e.
# inside $(VENV), nothing is registered globally.
$(STAMP): pyproject.toml requirements.lock
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	if $(BIN)/python -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then \
	  $(BIN)/python -m pip install -r requirements.lock && $(BIN)/python -m pip install --no-deps -e .; \
	else \
	  echo "venv: requirements.lock is resolved for Python 3.11, this is $$($(BIN)/python -V): installing pyproject's ranges (not locked)" >&2; \
	  $(BIN)/python -m pip install -e '.[dev]'; \
	fi
	$(BIN)/python tools/check_kernel.py python3 \
	  || { $(BIN)/python -m ipykernel install --sys-prefix --name python3 \
	       && $(BIN)/python tools/check_kernel.py python3; }
	touch $@

venv: $(STAMP) ## Create/update the virtualenv in .venv (exact versions of requirements.lock, then hexlib itself)

# The lock file: exact versions of everything `make venv` installs, resolved by uv from the ranges of
# pyproject.toml (Python 3.11, x86-64 Linux).  `make lock` refreshes it; commit the result.
LOCK_CMD := uv pip compile pyproject.toml --extra dev --python-version 3.11 --python-platform x86_64-unknown-linux-gnu --no-header --upgrade -o requirements.lock
lock: $(STAMP) ## Refresh requirements.lock from pyproject.toml's ranges (uv pip compile), then reinstall
	$(BIN)/python -m pip install -q uv
	$(BIN)/$(LOCK_CMD)
	$(BIN)/python -m pip install -r requirements.lock
	touch $(STAMP)

# ---------------------------------------------------------------------------
# Reproduction: execute every notebook with papermill, export HTML, write index.
# Warm-up: compile (or load) the numba kernels once, so the first notebook's timing and the first
# test do not carry the ~30 s compile after a library edit.
WARMUP := $(BIN)/python -c "import hexlib; r = hexlib.nominal_robot(); \
  hexlib.walking_speed([r], 500.0, 0.5, transient_s=0.01, window_s=0.01); \
  hexlib.simulate(r, 500.0, 0.5, transient_s=0.01, window_s=0.01); \
  from hexlib.model.reference import reference_walking_speed as f; f(r, 500.0, 0.5, transient_s=0.0, window_s=0.004)"

$(SRC_STAMP): $(SRC_FILES) | $(STAMP)
	@mkdir -p $(@D)
	$(WARMUP)
	touch $@

# Execute one notebook.  The kernel's working directory is notebooks/, so the
# notebooks write ../figures/*.{png,pdf} and ../data/results/*.csv themselves.
# On failure the partial output is kept as build/notebooks/NN_x.FAILED.ipynb.
build/notebooks/%.ipynb: notebooks/%.ipynb $(SRC_STAMP) | $(STAMP)
	@mkdir -p $(@D) figures data/results build/timings
	@start=$$(date +%s); \
	$(KERNEL_ENV) $(BIN)/papermill -k python3 --cwd notebooks $(PAPERMILL_OPTS) $< $@ \
	  || { mv -f $@ $(basename $@).FAILED.ipynb 2>/dev/null || true; \
	       echo "papermill failed on $< (partial output: $(basename $@).FAILED.ipynb)" >&2; \
	       exit 1; }; \
	echo "$*,$$(( $$(date +%s) - start ))" > build/timings/$*.csv
	@rm -f $(basename $@).FAILED.ipynb

# Chain: each executed notebook also depends on the previous one's executed
# output, so they run strictly in order and NN_x may read CSVs written by
# earlier notebooks (also under `make -j`).
_prev :=
$(foreach nb,$(EXECUTED),$(if $(_prev),$(eval $(nb): $(_prev)))$(eval _prev := $(nb)))

# Landscape atlas (input of notebooks 07+): every robot of each pool simulated once on the
# frequency x duty-cycle grid.  Committed under data/atlas/.  Each file stores a digest of all its
# inputs (robots regenerated from the parameter files, model version, settings, grid, pool); the
# stamp below re-checks it whenever a library or data file changes and rebuilds exactly the
# missing or stale pools (resumable: finished cells are cached in data/atlas/cache/).
ATLAS_STAMP := build/.atlas.stamp
$(ATLAS_STAMP): $(SRC_FILES) | $(STAMP)
	@mkdir -p $(@D)
	$(BIN)/python -m hexlib.atlas_build build --if-stale
	touch $@
$(EXECUTED): $(ATLAS_STAMP)

atlas: $(STAMP) ## Build missing or stale landscape atlases data/atlas/*.npz (python -m hexlib.atlas_build build --if-stale)
	$(BIN)/python -m hexlib.atlas_build build --if-stale
	@mkdir -p build && touch $(ATLAS_STAMP)

build/html/%.html: build/notebooks/%.ipynb | $(STAMP)
	@mkdir -p $(@D)
	$(BIN)/jupyter nbconvert --to html --output-dir $(@D) $<
	$(BIN)/python tools/html_alt_text.py $@

reproduce: $(EXECUTED) $(HTML) | $(STAMP) ## Execute all notebooks/NN_*.ipynb in order -> build/notebooks, build/html/index.html
	@mkdir -p build/html
	@if [ -z "$(NOTEBOOKS)" ]; then echo "reproduce: no notebooks matching notebooks/[0-9][0-9]_*.ipynb yet"; fi
	$(BIN)/python tools/results_tables.py
	$(BIN)/python tools/reproduction_report.py
	$(BIN)/python tools/make_book.py
	$(BIN)/python tools/make_index.py --html-dir build/html --notebook-dir build/notebooks --fallback-dir notebooks

dist: $(STAMP) ## Pack the data an installed hexlib needs -> build/dist/hexlib-data-<version>.tar.gz (python -m hexlib.data extract)
	$(BIN)/python tools/make_dist.py

book: $(STAMP) ## Build the book of the executed notebooks (Jupyter Book, offline) -> build/book/_build/html/index.html
	$(BIN)/python tools/make_book.py

verify: $(STAMP) ## Print the reproduction report (regenerated tables vs git HEAD); exit 1 if a verdict changed
	$(BIN)/python tools/reproduction_report.py --print --strict

# Deliberate: the committed notebooks carry their outputs (figures, tables),
# so they can be read on GitHub without running anything.  `cp -p` keeps the
# build outputs' mtimes, so this does not make `reproduce` stale again.
publish: $(EXECUTED) ## Copy executed notebooks from build/notebooks over notebooks/ (deliberately commits outputs)
	@if [ -z "$(EXECUTED)" ]; then echo "publish: nothing to publish (no notebooks)"; fi
	@for nb in $(EXECUTED); do echo "cp -p $$nb notebooks/"; cp -p "$$nb" notebooks/; done

# ---------------------------------------------------------------------------
# Tests.  pytest exit status 5 ("no tests collected") is not a failure while
# the test suite is still being written; any other non-zero status is.
# `make test` = fast unit tests (-m "not slow") + every notebook through nbval at smoke size
# (HEXLIB_SMOKE=1: small sizes, outputs under build/smoke/); `make test-slow` adds the slow tests
# (the fresh solve_ivp reference run among them).  Full-size notebooks: `make reproduce`.
UNIT_MARKS ?= not slow
test-unit: $(STAMP) ## The unit tests only (not slow); .ci/run repeats them under OPENBLAS_CORETYPE=Sandybridge
	$(WARMUP)
	rc=0; $(TEST_ENV) $(BIN)/python -m pytest -p no:cacheprovider -m "$(UNIT_MARKS)" $(PYTEST_OPTS) tests || rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "test: no tests collected in tests/"; \
	elif [ $$rc -ne 0 ]; then exit $$rc; fi

test: $(STAMP) citation test-unit ## Unit tests (not slow) + nbval of every notebook at smoke size (HEXLIB_SMOKE=1)
	@if [ -z "$(NOTEBOOKS)" ]; then \
	  echo "test: no notebooks matching notebooks/[0-9][0-9]_*.ipynb -- skipping nbval"; \
	else \
	  echo "HEXLIB_SMOKE=1 $(KERNEL_ENV) $(BIN)/python -m pytest -p no:cacheprovider --nbval-lax --nbval-current-env --nbval-sanitize-with tools/nbval_sanitize.cfg $(NOTEBOOKS)"; \
	  HEXLIB_SMOKE=1 $(KERNEL_ENV) $(BIN)/python -m pytest -p no:cacheprovider --nbval-lax --nbval-current-env \
	    --nbval-sanitize-with tools/nbval_sanitize.cfg $(PYTEST_OPTS) $(NOTEBOOKS); \
	fi

lint: $(STAMP) ## ruff check of the library, tests and tools (config in pyproject.toml)
	$(BIN)/ruff check hexlib tests tools benchmarks

# Registration 1, then amendment 1 (data/calibration.toml); each stage is cached and resumable.
calibration: $(STAMP) ## Run the pre-registered calibration (data/calibration.toml) -> data/calibration/ (~2 h on 2 cores, resumable)
	for st in screen refine confirm heldout; do $(BIN)/python -m hexlib.calibration run $$st; done
	for st in screen refine confirm heldout; do $(BIN)/python -m hexlib.calibration run $$st --amendment 1; done

claims: $(STAMP) ## Simulator-in-the-loop Fig. 10 swarms of the claims (fresh robots) -> data/claims/ (30-60 min on 2 cores, resumable)
	$(BIN)/python -m hexlib.claims simulate

# Amendment 2 of data/claims.toml: the atlas-v2 pools (parts of 100 robots, ~15-25 min each on 2 cores),
# then its registered runs in seed chunks; both resume at the first missing part or chunk, and every
# finished part or chunk is a file to commit
atlas-v2: $(STAMP) ## Build the missing atlas-v2 parts (data/atlas/v2/, d1.0 first; resumable; status: python -m hexlib.atlas_build status-v2)
	$(BIN)/python -m hexlib.atlas_build build-v2

# diversity last: it needs the diversity pools, which are built after d1.0 (the simulated parts need no atlas)
AMENDMENT2_PARTS ?= fresh central_200 central_50 sa_pso indiv size simulated_50 simulated_200 diversity
amendment2: $(STAMP) ## Run amendment 2's registered parts (data/claims/a2/; AMENDMENT2_PARTS=...; status: python -m hexlib.powered status)
	$(BIN)/python -m hexlib.powered run $(foreach p,$(AMENDMENT2_PARTS),--part $(p))

# CITATION.cff is validated with cffconvert, which pins jsonschema < 4 (the notebook stack needs >= 4),
# so it lives in its own small virtualenv under build/.
CFF_VENV := build/cffconvert-venv
$(CFF_VENV)/.installed:
	$(PYTHON) -m venv $(CFF_VENV)
	$(CFF_VENV)/bin/python -m pip install -q 'cffconvert==2.0.0'
	touch $@

citation: $(CFF_VENV)/.installed ## Validate CITATION.cff (cffconvert --validate)
	$(CFF_VENV)/bin/cffconvert --validate -i CITATION.cff

test-slow: ## make test, slow unit tests included (fresh solve_ivp reference, ~+4 min)
	$(MAKE) test UNIT_MARKS="slow or not slow"

golden: $(STAMP) ## Recompute the committed reference speeds tests/data/reference_speeds.json (~8 min: 14 points x 8 drive-start members)
	$(BIN)/python tools/reference_golden.py

bench: $(STAMP) ## Run the benchmarks (benchmarks/bench.py; last line "bench: key=value ...", also build/bench.csv)
	$(TEST_ENV) $(BIN)/python benchmarks/bench.py

# JupyterLab refuses to start as root unless told (containers, Codespaces): pass --allow-root then.
LAB_PORT ?= 8888
LAB_IP ?= 127.0.0.1
LAB_TOKEN ?=
LAB_ROOT := $(if $(filter 0,$(shell id -u)),--allow-root,)
lab: $(STAMP) ## Start JupyterLab on notebooks/ (LAB_PORT=8888, LAB_IP=127.0.0.1, LAB_TOKEN=...; --allow-root as root)
	$(BIN)/jupyter lab --notebook-dir=notebooks --no-browser --ServerApp.port=$(LAB_PORT) \
	  --ServerApp.port_retries=0 --ServerApp.ip=$(LAB_IP) $(LAB_ROOT) \
	  $(if $(LAB_TOKEN),--IdentityProvider.token=$(LAB_TOKEN),)

clean: ## Remove build/ (executed notebooks, HTML, stamps; keeps .venv)
	rm -rf build
