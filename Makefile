# ballistic_sim developer entry points. `make test` on a fresh clone builds .venv and runs the tests;
# nothing needs to be sourced (ROS 2 comes from PyPI wheels, see requirements.txt).

SHELL := /bin/bash

# CPython 3.12: a python3.12 on PATH that really runs (a pyenv shim for a version that is not
# selected fails, so it is tried, not trusted), else pyenv's own 3.12.x builds.
ifndef PYTHON
PYTHON := $(shell for p in "$$(command -v python3.12 2>/dev/null)" \
	$$(ls -d "$${PYENV_ROOT:-$$HOME/.pyenv}"/versions/3.12*/bin/python3.12 \
	         /root/.pyenv/versions/3.12*/bin/python3.12 2>/dev/null | sort -rV); do \
	  [ -n "$$p" ] && "$$p" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' 2>/dev/null \
	  && { echo "$$p"; break; }; done)
endif

VENV := .venv
STAMP := $(VENV)/.installed
PIP := $(VENV)/bin/python -m pip --no-input --disable-pip-version-check
SCENE := config/stromboli_table2.yaml

# Keep DDS discovery on this machine: tests publish and subscribe, and need no other host.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: all .venv demo test constraints clean
all: test

# Rebuilt only when what it is made from changes. The package is installed editable so the tests
# and console scripts run the working tree. `--use-pep517` makes pip build an editable wheel, whose
# console scripts pip writes to .venv/bin (a legacy `setup.py develop` would follow setup.cfg and put
# them in .venv/lib/ballistic_sim); `--no-build-isolation` builds with the pinned setuptools.
.venv: $(STAMP)
$(STAMP): requirements.txt constraints.txt setup.py setup.cfg package.xml scripts/ament_prefix.sh
	@test -n "$(PYTHON)" || { echo "error: no CPython 3.12 found on PATH or under pyenv;" \
	  "install one (pyenv install 3.12) or run make PYTHON=/path/to/python3.12" >&2; exit 1; }
	@echo "using $(PYTHON)"
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(PIP) install --progress-bar off -r requirements.txt
	$(PIP) install --no-deps --no-build-isolation --use-pep517 -e .
	bash scripts/ament_prefix.sh $(VENV)
	@touch $@

# The ROS 2 interface package msg_defs/ballistic_sim_msgs, built by colcon into the .venv's own
# prefix (scripts/build_msgs.sh says how, and which fixes the PyPI wheels need). It needs the
# installed venv, so it comes after $(STAMP), and is rebuilt when its sources or the venv change.
MSGS_STAMP := $(VENV)/.msgs-built
MSG_SOURCES := $(shell find msg_defs -type f 2>/dev/null)
.PHONY: msgs
msgs: $(MSGS_STAMP)
.venv demo test: $(MSGS_STAMP)
$(MSGS_STAMP): $(STAMP) scripts/build_msgs.sh $(MSG_SOURCES)
	bash scripts/build_msgs.sh $(VENV)
	@touch $@

demo: $(STAMP)
	$(VENV)/bin/ballistic-sim simulate $(SCENE) --out recordings/demo --mcap recordings/demo/eruption.mcap \
	  --rrd recordings/demo/eruption.rrd
	$(VENV)/bin/ballistic-sim simulate $(SCENE) --no-collisions --out recordings/demo_nocollisions
	$(VENV)/bin/ballistic-sim plot recordings/demo --compare recordings/demo_nocollisions

test: $(STAMP)
	$(VENV)/bin/python -m pytest -q tests

# Speed benchmarks, side by side in one run: cost per event against N, exact DES against fixed-step
# integration (speed against landing error), ensemble throughput on 1 and 2 cores. Writes
# benchmarks/results/speed.{json,md} and PNGs (under 15 min on 2 cores; `benchmarks/speed.py --quick`
# is a one-minute check that writes benchmarks/results/quick/); then the terrain benchmark (Table 2 on a
# 2000 x 2000 DEM against flat ground, DEM loading: benchmarks/results/terrain.{json,md}); then Table 2
# with drag against vacuum and the reference engine (benchmarks/results/air_engine.{json,md}, ~3 min),
# the same at 2e4 bombs (results/air_2e4/, ~12 min: all pairs under drag takes ~10 of them), and Table 2
# with drag on a DEM against flat ground (results/air_dem.{json,md}).
.PHONY: bench
bench: $(STAMP)
	$(VENV)/bin/python benchmarks/speed.py
	$(VENV)/bin/python benchmarks/terrain.py
	$(VENV)/bin/python benchmarks/air_engine.py --python
	$(VENV)/bin/python benchmarks/air_engine.py --set bursts.particles_per_burst.mean=200 --repeat 1 \
	  --out benchmarks/results/air_2e4
	$(VENV)/bin/python benchmarks/air_dem.py

# Rewrites constraints.txt from what is installed in .venv (real distributions only: the ROS
# wheels also ship *.egg-info folders that pip would list but that are not on PyPI).
constraints: $(STAMP)
	{ head -3 constraints.txt; $(VENV)/bin/python -c 'import importlib.metadata as m; \
	  ds = {d.metadata["Name"]: d.version for d in m.distributions() \
	        if str(getattr(d, "_path", "")).endswith(".dist-info")}; \
	  [print(f"{n}=={v}") for n, v in sorted(ds.items(), key=lambda kv: kv[0].lower()) \
	   if n.lower() not in ("pip", "ballistic_sim", "ballistic-sim")]'; } > constraints.txt.new
	mv constraints.txt.new constraints.txt

clean:
	rm -rf $(VENV) build install log *.egg-info .pytest_cache .hypothesis
	rm -rf recordings/demo recordings/demo_nocollisions
	find . -name __pycache__ -type d -prune -exec rm -rf {} +

# The ensemble/sweep figures in docs/sweep/ and docs/ensemble/ (the paper's Figs 5-9 and a Table 2
# hazard map; about 2 min on 2 cores, wall times in docs/sweep/wall_times.json).
.PHONY: figures-sweep
figures-sweep: $(STAMP)
	$(VENV)/bin/python docs/make_sweep_figures.py
