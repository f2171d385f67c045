# caftrack: `make test`, `make lint` and `make demo` each create .venv and install what they need.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: test lint demo venv bench-speed clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# The CPU build of torch 2.13.0 (an unpinned torch would pull a multi-GB CUDA build).
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e '.[test,toolkits,lint]'
	# vot-toolkit requires opencv-python, whose cv2 replaces the contrib build's (no CSRT, no
	# legacy trackers): remove it and lay the contrib build's files down again.
	$(PY) -m pip uninstall --quiet -y opencv-python
	$(PY) -m pip install --quiet --force-reinstall --no-deps \
		"opencv-contrib-python-headless==$$($(PY) -c 'import importlib.metadata as m; print(m.version("opencv-contrib-python-headless"))')"
	$(PY) -c 'import cv2; cv2.TrackerCSRT_create; cv2.legacy.TrackerMOSSE_create'
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q

# ruff (pyflakes, pycodestyle errors, import order) on all Python code; mypy on src/ (pyproject.toml)
lint: $(STAMP)
	$(VENV)/bin/ruff check src tests examples benchmarks
	$(VENV)/bin/mypy

demo: $(STAMP)
	$(PY) examples/demo.py --out demo-out

bench-speed: $(STAMP)
	$(PY) benchmarks/speed.py

clean:
	rm -rf $(VENV) demo-out build dist src/*.egg-info
