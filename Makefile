# The README's two commands, `make book` and `make test`, work on a fresh clone; the other targets serve them.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
export TETHERLIB_CACHE_DIR ?= $(CURDIR)/.cache/tetherlib

.PHONY: test test-quick book bench clean clean-numba-cache browser-deps lab lab-refresh bytecode package-data

## The venv from requirements.txt, installed by uv (pinned below, put into the venv by pip), which fetches and
## unpacks the requirements in parallel, several times faster than pip; pip is the fallback when uv fails. One line
## while it works; its log goes to .venv/install.log, shown only if pip fails too.
## --compile-bytecode, as pip does: else the first import of numba, SciPy or Jupyter compiles their sources, once,
## or in every process where PYTHONDONTWRITEBYTECODE is set.
UV_VERSION := 0.13.8
PIP_INSTALL := $(PY) -m pip install --quiet --disable-pip-version-check --root-user-action=ignore
$(STAMP): requirements.txt pyproject.toml
	@echo "setting up $(VENV) from requirements.txt (uv, about 30 s the first time)"
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@{ $(PIP_INSTALL) uv==$(UV_VERSION) && $(VENV)/bin/uv pip install --quiet --compile-bytecode --python $(PY) -r requirements.txt; } \
		>$(VENV)/install.log 2>&1 || { echo "uv failed (.venv/install.log): installing with pip (about 2.5 min)"; \
		$(PIP_INSTALL) -r requirements.txt >>$(VENV)/install.log 2>&1 || { cat $(VENV)/install.log; exit 1; }; }
	@touch $(STAMP)

venv: $(STAMP)

## tetherlib's own bytecode and the book's studies' (book/studies), for the same reason (an editable install is
## not compiled); next to nothing when it is up to date. A file that does not compile is left to the import.
bytecode: $(STAMP)
	@$(PY) -m compileall -q tetherlib book/studies >/dev/null || true

## Debian's Chromium for the browser test (playwright drives it; it never downloads a browser).
browser-deps:
	@command -v chromium >/dev/null || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; }

node_modules: package.json package-lock.json
	@echo "installing the book's JavaScript (npm ci)"
	@npm ci --no-audit --no-fund --loglevel=error >/dev/null
	@touch node_modules

## Every chapter run by papermill (two at a time), then the HTML book in _build/html (offline: no CDN).
## One line per chapter and a summary.
book: $(STAMP) node_modules bytecode
	@$(PY) tools/build_book.py

## Every test (library, CLI, chapters, browser) and the 15 slowest. The chapter and browser tests check
## the book `make book` built when it is newer than its sources, else a draft built at fast parameters;
## both use the same cache ($(TETHERLIB_CACHE_DIR)).
test: $(STAMP) node_modules browser-deps bytecode
	$(PY) -m pytest --durations=15

## JupyterLab on a working copy of the book's chapters: lab/ (git-ignored), made from book/ on first use by
## tools/lab_workspace.py, which keeps a reader's edits (`make lab-refresh` makes copies afresh, asking first for an
## edited one). Server, widget front-ends, jupyterlab-myst and the python3 kernel all from .venv (jupyter_client runs a
## kernelspec's "python" as the server's own interpreter); the kernels import the book's studies from book/.
## tools/jupyterlab/: the settings' defaults (no news pop-up, no update check) and the extension that fills in the
## book's glue, numbers and captions; JupyterLab's layout is kept in .cache/jupyterlab. Widgets are saved as a note,
## without their state (tools/lab_workspace.py). Options: LAB_ARGS="--no-browser --port=8899" (options not set here),
## LAB_ROOT, LAB_WORKSPACES.
LAB_ARGS ?=
LAB_ROOT ?= $(CURDIR)/lab
LAB_CONFIG := $(CURDIR)/tools/jupyterlab
LAB_WORKSPACES ?= $(CURDIR)/.cache/jupyterlab/workspaces
lab: $(STAMP) bytecode
	@$(PY) tools/lab_workspace.py prepare "$(LAB_ROOT)"
	JUPYTER_PREFER_ENV_PATH=1 PATH="$(CURDIR)/$(VENV)/bin:$$PATH" \
	    PYTHONPATH="$(CURDIR)/book:$(CURDIR)/tools$${PYTHONPATH:+:$$PYTHONPATH}" \
	    $(VENV)/bin/jupyter-lab --ServerApp.root_dir="$(LAB_ROOT)" \
	    --MappingKernelManager.default_kernel_name=python3 --ContentsManager.pre_save_hook=lab_workspace.without_widget_state \
	    --LabApp.app_settings_dir="$(LAB_CONFIG)/settings" --LabApp.extra_labextensions_path="$(LAB_CONFIG)/labextensions" \
	    --LabApp.workspaces_dir="$(LAB_WORKSPACES)" \
	    $$( [ "$$(id -u)" = 0 ] && echo --allow-root ) $(LAB_ARGS)

## The working copy's chapters made afresh from book/ (CHAPTERS="05_explorer 02_dimensional" for some); an edited
## copy only after asking, and kept in lab/.replaced/.
CHAPTERS ?=
lab-refresh: $(STAMP)
	@$(PY) tools/lab_workspace.py refresh "$(LAB_ROOT)" $(CHAPTERS)

## The fast subset while developing.
test-quick: $(STAMP) bytecode
	$(PY) -m pytest -m "not slow and not book and not browser"

## The benchmarks, each adding its figures to benchmarks/RESULTS.md; first this checkout's maps against the commit
## in benchmarks/baseline_commit.txt (alternating processes), so that a slowdown shows the day it lands.
bench: $(STAMP) bytecode
	$(PY) benchmarks/bench_regression.py
	$(PY) benchmarks/bench_deployment.py
	$(PY) benchmarks/bench_distributed.py
	$(PY) benchmarks/bench_cold_start.py

## After an edit to tetherlib/core/*.py: the package data made from the kernels, rebuilt (the first map's compiled
## kernel, tetherlib/data/kernels, and the explorer's background map; tests fail until both are current).
package-data: $(STAMP)
	$(PY) tools/ship_kernels.py
	$(PY) tools/explorer_background.py

## numba's compiled kernels cached next to their sources; deleting them only frees disk space (the cache is keyed on
## the kernels' sources: docs/caching.md). The package's own, tetherlib/data/kernels, stay.
clean-numba-cache:
	find tetherlib book/studies \( -name '*.nbi' -o -name '*.nbc' \) -not -path 'tetherlib/data/kernels/*' -delete  # not the shipped kernel

## The built book, its staging folder, the sweep cache and numba's cache.
clean: clean-numba-cache
	rm -rf _build _staging .cache
