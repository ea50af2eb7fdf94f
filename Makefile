# escvs_ros developer entry points. Everything runs from the project venv (.venv), which is
# created from `python3` on PATH and populated from requirements-dev.txt (ROS 2 Jazzy wheels
# from PyPI, no system ROS needed).
#
#   make setup   create/refresh .venv (re-runs only when requirements*/packaging files change)
#   make test    run the test suite (pytest) with the project's ROS environment
#   make demo    run the main closed-loop demo
#   make bench   run the benchmarks
#   make docs    build the docs (Sphinx, warnings as errors) into docs/_build/html
#   make clean   remove build/test artefacts (keeps .venv and the out/, runs/ results;
#                `make distclean` also removes .venv)

SHELL := /bin/bash
.DEFAULT_GOAL := test

PYTHON_BOOTSTRAP ?= python3
VENV    := $(CURDIR)/.venv
PY      := $(VENV)/bin/python
PIP     := $(PY) -m pip
STAMP   := $(VENV)/.stamp
PKG     := escvs_ros

# Console scripts declared in setup.py (kept in sync by test/test_packaging.py).
EXECUTABLES := controller delay_injector noise_injector fault_injector recorder \
               objective lifecycle_controller \
               satellite_sim quadcopter_sim unicycle_sim mujoco_sim \
               escvs-sim escvs-run escvs-analyze escvs-sweep escvs-tune escvs-verify

# ---- ROS environment for every ROS process started from here ------------------------------
# Discovery stays on loopback; each run gets its own domain (override: make test ROS_DOMAIN_ID=n).
ROS_DOMAIN_ID ?= 57
ROS_LOG_DIR ?= $(CURDIR)/.ros_log
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID
export ROS_LOG_DIR
export AMENT_PREFIX_PATH := $(VENV)
export FASTRTPS_DEFAULT_PROFILES_FILE := $(CURDIR)/config/fastdds_profile.xml
export PYTHONUNBUFFERED := 1

PYTEST_ARGS ?=
TEST_WORKERS ?= 2
DEMO_CONFIG ?= config/quad.yaml
DEMO_ARGS   ?= --duration 60
DEMO_DIR    ?= runs/demo

.PHONY: setup register test demo bench docs clean distclean

setup: $(STAMP) register

# The editable install is forced through PEP 517/660 (--use-pep517): pip then writes the
# console scripts into .venv/bin. Without it, pip falls back to the legacy `setup.py develop`
# whenever the `wheel` package happens to be installed, and setup.cfg's [develop] script_dir
# (needed by colcon) would send the scripts to .venv/lib/escvs_ros instead of .venv/bin.
# The editable wheel installs no data_files, so the package is then registered in the venv's
# ament index by hand (`register`, run by every `make setup`), which makes the venv look like
# a colcon install prefix too: share/escvs_ros/package.xml, share/escvs_ros/{config,launch,models}
# as REAL directories holding one symlink per source file (ros2 launch's package lookup walks
# the share directory with os.walk, which does not enter symlinked directories), and
# lib/escvs_ros/<executable> -> ../../bin/<executable>. Links of deleted files are removed.
# The install ends by compiling every numba kernel (escvs_ros.cli.precompile, about 30-60 s) into
# numba's default cache, the __pycache__ folders beside the sources, which every later process
# finds however it is started (make, a console script, ros2 run, python -m): otherwise the first
# start of each node compiles its own kernels (4-8 s per process on 2 loaded cores). No
# NUMBA_CACHE_DIR is set here, so that runs outside make use the same cache.
SHARE      := $(VENV)/share/$(PKG)
SHARE_DATA := $(wildcard config/*.yaml config/*.xml launch/*.launch.py) \
              $(patsubst plant_sims/%,%,$(wildcard plant_sims/models/*.xml))

$(STAMP): $(wildcard requirements*.txt) setup.py setup.cfg package.xml
	@test -x $(PY) || $(PYTHON_BOOTSTRAP) -m venv $(VENV)
	$(PIP) install -r requirements-dev.txt
	$(PIP) install --no-deps --use-pep517 -e .
	$(PY) -m escvs_ros.cli.precompile
	@touch $@

register: $(STAMP)
	@mkdir -p $(VENV)/share/ament_index/resource_index/packages $(SHARE) $(VENV)/lib/$(PKG)
	@touch $(VENV)/share/ament_index/resource_index/packages/$(PKG)
	@ln -sfn $(CURDIR)/package.xml $(SHARE)/package.xml
	@for d in config launch models; do \
	  if [ -L $(SHARE)/$$d ]; then rm -f $(SHARE)/$$d; fi; mkdir -p $(SHARE)/$$d; \
	  find $(SHARE)/$$d -maxdepth 1 -type l ! -exec test -e {} \; -delete; done
	@for f in $(SHARE_DATA); do \
	  case $$f in models/*) src=plant_sims/$$f;; *) src=$$f;; esac; \
	  ln -sfn $(CURDIR)/$$src $(SHARE)/$$f; done
	@for exe in $(EXECUTABLES); do ln -sfn ../../bin/$$exe $(VENV)/lib/$(PKG)/$$exe; done

# Two test processes (pytest-xdist): most of a test's time is its nodes starting and waiting on
# one another, so two run side by side even on a 2-core machine with a core already busy; each
# worker takes its own block of ROS domains above ROS_DOMAIN_ID (test/support/harness.py).
# TEST_WORKERS=0 runs the suite in one process.
test: setup
	@mkdir -p $(ROS_LOG_DIR)
	$(PY) -m pytest -q -n $(TEST_WORKERS) test $(PYTEST_ARGS)

# The main job: a lockstep closed loop over DDS (plant, controller and recorder in separate
# processes), recorded to a rosbag2 bag, then the bag analysed offline (metrics + figures).
demo: setup
	@mkdir -p $(ROS_LOG_DIR)
	rm -rf $(DEMO_DIR)
	$(VENV)/bin/escvs-run $(DEMO_CONFIG) $(DEMO_ARGS) --record $(DEMO_DIR)/bags --out $(DEMO_DIR)/run
	$(VENV)/bin/escvs-analyze $(DEMO_DIR)/bags --out $(DEMO_DIR)/analysis

bench: setup
	@mkdir -p $(ROS_LOG_DIR)
	$(PY) bench/run_all.py

# The docs as rosdoc2 would find them (docs/conf.py); the parameter, ~/state and console-tool
# reference pages are generated from the code by conf.py at each build (docs/reference/generated/).
docs: setup
	$(PY) -m sphinx -W --keep-going -b html docs docs/_build/html

clean:
	rm -rf build install log .ros_log .numba_cache .pytest_cache .hypothesis *.egg-info docs/_build docs/reference/generated
	find . \( -path ./.venv -o -path ./.git \) -prune -o -type d -name __pycache__ -exec rm -rf {} +
	rm -f $(STAMP)

distclean: clean
	rm -rf $(VENV)
