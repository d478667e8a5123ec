# Developer entry points.  Every target that runs code uses the repo-local
# virtualenv .venv/, created from PyPI by `make venv` (a dependency of them all),
# with the exact versions of constraints.txt (also for the isolated build: PIP_CONSTRAINT).

SHELL := /bin/bash
.DEFAULT_GOAL := test

PYTHON ?= python3
VENV := .venv
VBIN := $(VENV)/bin
STAMP := $(VENV)/.fracpd_ros-installed

# Keep DDS traffic on this machine, in a domain of our own.  Discovery range is
# forced; the domain id may be overridden (e.g. `ROS_DOMAIN_ID=7 make test`).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_STATIC_PEERS :=
export ROS_DOMAIN_ID ?= 42
unexport ROS_LOCALHOST_ONLY

# mypy fails on an empty bench/, so add bench scripts only when there are some.
MYPY_TARGETS := fracpd_ros test $(wildcard bench/*.py)
DEMO_ARGS ?=

.PHONY: venv test lint format typecheck pytest demo bench clean distclean

venv: $(STAMP)

# Re-installs only when the packaging files change.  `pip install 'pip>=23.1'`
# is a no-op unless the venv's pip is older than that.
$(STAMP): setup.py setup.cfg pyproject.toml constraints.txt
	@test -x $(VBIN)/python || $(PYTHON) -m venv $(VENV)
	@touch $(VENV)/COLCON_IGNORE
	$(VBIN)/python -m pip install --quiet 'pip>=23.1'
	PIP_CONSTRAINT=$(CURDIR)/constraints.txt $(VBIN)/python -m pip install --quiet --editable '.[ros,test]'
	$(VBIN)/python -m pip check
	@touch $@

lint: venv
	$(VBIN)/ruff check .
	$(VBIN)/ruff format --check .

format: venv
	$(VBIN)/ruff check --fix .
	$(VBIN)/ruff format .

typecheck: venv
	$(VBIN)/mypy $(MYPY_TARGETS)

pytest: venv
	$(VBIN)/pytest

test: lint typecheck pytest

# One run directory per demo: a bag per law, the table and figures computed from them.
RUN_DIR ?= runs/$(shell date +%Y%m%d-%H%M%S)

demo: venv
	$(VBIN)/fracpd-bringup --bag $(RUN_DIR) $(DEMO_ARGS)
	$(VBIN)/fracpd-analyze $(RUN_DIR)/pd $(RUN_DIR)/pd_mu $(RUN_DIR)/pdd_half \
	    --json $(RUN_DIR)/table4.json --plots $(RUN_DIR)/figures --csv $(RUN_DIR)/csv

bench: venv
	@shopt -s nullglob; for script in bench/*.py; do \
	    echo "== $$script"; $(VBIN)/python "$$script" || exit 1; \
	done

clean:
	rm -rf build install log runs out .mypy_cache .ruff_cache .pytest_cache *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)
