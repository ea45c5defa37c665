# DextGen: `make demo` runs the main job, `make test` runs the tests. Both set up first.
PYTHON ?= python3
VENV ?= .venv
# A CPU build of torch by default; GPU users: make setup TORCH_SPEC="torch==2.13.0" TORCH_INDEX=...
TORCH_SPEC ?= torch==2.13.0
TORCH_INDEX ?=
PY := $(VENV)/bin/python
STAMP := $(VENV)/.dextgen-setup
DEMO_DIR ?= out/demo
CUBE_POLICY := docs/results/parallel_jaw_cube_s0
BARRETT_POLICY := docs/results/experiments/exploration_reduced/grasped_start_demos_bc_s0
PYTEST_ARGS ?= -n 2 -rs

.PHONY: setup sysdeps test demo clean-demo help

help:
	@echo "make demo   - set up, train a short policy, plot it, record videos, then evaluate and render the committed grasping policies ($(DEMO_DIR))"
	@echo "make test   - set up, then run the test suite"
	@echo "make setup  - create $(VENV), install torch ($(TORCH_SPEC)) and the project with test extras"

setup: $(STAMP)

$(STAMP): pyproject.toml Makefile
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q "$(TORCH_SPEC)" $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX),)
	$(PY) -m pip install -q -e ".[test,tensorboard]"
	@$(MAKE) --no-print-directory sysdeps
	@touch $(STAMP)

# Offscreen rendering needs EGL (Mesa); the browser viewer's screenshots and tests (dextgen view
# --screenshot) a headless Chromium. Each is installed with apt when missing and we may (root).
sysdeps:
	@if ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1'; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  echo "installing EGL for offscreen rendering: libegl1 libegl-mesa0 libgl1-mesa-dri"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libegl1 libegl-mesa0 libgl1-mesa-dri) \
	    || echo "warning: could not install EGL; rendering will be unavailable"; \
	else echo "note: libEGL not found; install libegl1 libegl-mesa0 libgl1-mesa-dri to render videos"; fi
	@if command -v chromium >/dev/null || command -v chromium-browser >/dev/null || command -v google-chrome >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  echo "installing chromium for the browser viewer's screenshots and tests"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) \
	    || echo "warning: could not install chromium; dextgen view --screenshot will be unavailable"; \
	else echo "note: chromium not found; install it (apt-get install chromium) for dextgen view --screenshot"; fi

test: setup
	$(PY) -m pytest $(PYTEST_ARGS)

demo: setup
	$(VENV)/bin/dextgen scene --hand parallel_jaw --object cube --image $(DEMO_DIR)/scene_parallel_jaw.png
	$(VENV)/bin/dextgen train --env DextGen/ParallelJawReach-v2 --config configs/reach_small.yaml --seed 0 --out $(DEMO_DIR)/reach
	$(VENV)/bin/dextgen plot $(DEMO_DIR)/reach --out $(DEMO_DIR)/reach_success.png
	$(VENV)/bin/dextgen eval --policy $(DEMO_DIR)/reach --episodes 40 --json
	$(VENV)/bin/dextgen render --checkpoint $(DEMO_DIR)/reach --episodes 2 --out $(DEMO_DIR)/reach_policy.mp4
	$(VENV)/bin/dextgen scripted --hand parallel_jaw --object cube --episodes 2 --seed 0 --video $(DEMO_DIR)/scripted_cube.mp4
	@echo "the committed policies that grasp: the parallel-jaw cube and the BarrettHand sphere (grasped starts + demonstrations)"
	$(VENV)/bin/dextgen eval --policy $(CUBE_POLICY) --episodes 20 --json
	$(VENV)/bin/dextgen render --checkpoint $(CUBE_POLICY) --episodes 1 --seed 4 --out $(DEMO_DIR)/cube_policy.mp4
	$(VENV)/bin/dextgen eval --policy $(BARRETT_POLICY) --episodes 20 --json
	$(VENV)/bin/dextgen render --checkpoint $(BARRETT_POLICY) --episodes 1 --seed 4 --out $(DEMO_DIR)/barrett_policy.mp4
	@echo "demo outputs in $(DEMO_DIR)/:"; ls -1 $(DEMO_DIR)
	@echo "look at it in the browser: $(VENV)/bin/dextgen view --policy $(CUBE_POLICY) --seed 4  (then open http://127.0.0.1:8080/)"

clean-demo:
	rm -rf $(DEMO_DIR)
