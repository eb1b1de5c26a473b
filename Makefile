# badminton_rl: the two commands of the README, and helpers.
#   make demo   create .venv, install, run the main job on a built-in default (CPU)
#   make test   create .venv, install, run the test suite
PY      ?= python3
VENV    ?= .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
TORCH   ?= torch==2.13.0

.PHONY: demo test install lint clean

$(STAMP): pyproject.toml
	@test -x $(VPY) || $(PY) -m venv $(VENV)
	@# torch first, so that no CUDA build is pulled in by the package's torch>=2.11 requirement
	$(VPY) -m pip install -q --upgrade pip
	$(VPY) -m pip install -q $(TORCH)
	$(VPY) -m pip install -q -e '.[dev]'
	@touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VPY) -m badminton_rl.demo

test: $(STAMP)
	$(VPY) -m pytest -q

lint: $(STAMP)
	$(VPY) -m ruff check badminton_rl tools tests

clean:
	rm -rf $(VENV) outputs .pytest_cache
