# The README's commands.  Every target sets up .venv first (from nothing), so
# `make lab` and `make test` work on a fresh machine.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
export PATH := $(abspath $(VENV))/bin:$(PATH)
export MPLBACKEND ?= agg
export MUJOCO_GL ?= egl

.PHONY: setup lab test browser course lint format bench study sweep clean mujoco-gl mathjax

setup: $(STAMP)

$(STAMP): environment.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r environment.txt
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

lab: setup
	MPLBACKEND=module://matplotlib_inline.backend_inline $(VENV)/bin/jupyter lab --notebook-dir=notebooks

# Debian's Chromium for tests/test_browser.py (installed when missing and we
# are root; otherwise that test skips, saying how to install it).
browser:
	@command -v chromium >/dev/null || \
	  (DEBIAN_FRONTEND=noninteractive apt-get update -qq && \
	   DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null) || \
	  echo "chromium could not be installed: the browser test will skip"

test: setup browser mujoco-gl mathjax
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	$(PY) -m pytest -n 2 --dist loadgroup

# The executed course as static HTML in build/course/ (index.html first).
# BUDGET=default: the notebooks' own parameters; BUDGET=ci: the tests' tiny ones.
BUDGET ?= default
course: setup mathjax
	$(PY) -m gmrl_lite.course --budget $(BUDGET)

# Debian's MathJax 2.7 (libjs-mathjax), copied into build/course/mathjax/ so the
# site renders formulas offline (installed when missing and we are root;
# otherwise the pages load MathJax from a CDN).
mathjax:
	@test -f /usr/share/javascript/mathjax/MathJax.js || \
	  { [ "$$(id -u)" = 0 ] && apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libjs-mathjax >/dev/null; } || \
	  echo "mathjax: could not install libjs-mathjax (needs root): the course site's formulas need network access (a CDN)"

# MuJoCo renders headless through EGL (Mesa: libegl1, libgl1); MUJOCO_GL=osmesa
# is the software fallback (libosmesa6).  Installed once, as root, if missing.
mujoco-gl:
	@ldconfig -p | grep -q libEGL.so.1 && ldconfig -p | grep -q libOSMesa.so || \
	  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libegl1 libgl1 libegl-mesa0 libosmesa6 >/dev/null; } || \
	  echo "mujoco-gl: could not install the Mesa EGL/OSMesa libraries; MuJoCo rendering tests may fail"

lint: setup
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

format: setup
	$(PY) -m ruff format .
	$(PY) -m ruff check --fix .

bench: setup
	$(PY) -m gmrl_lite bench gm
	$(PY) -m gmrl_lite bench env
	$(PY) -m gmrl_lite bench a2c

# The paper's robot-cell study into data/robot_cell/ (resumable: finished runs are kept).
study: setup
	$(PY) -m gmrl_lite study robot-cell

# The committed sweeps under data/sweeps/ (resumable; WORKERS local processes, default all cores).
WORKERS ?=
sweep: setup
	$(PY) -m gmrl_lite sweep sweeps/robot_cell_grid.toml $(if $(WORKERS),--workers $(WORKERS))
	$(PY) -m gmrl_lite sweep sweeps/cartpole_grid.toml $(if $(WORKERS),--workers $(WORKERS))

clean:
	rm -rf build runs test-artifacts .pytest_cache
