# Two commands do all the set-up: `make run` (the simulated vehicle) and `make test`.
# Both build .venv on first use from requirements.lock (pinned), with nothing installed by hand:
# uv (pinned there too, bootstrapped by pip) installs it, about three times faster than pip;
# if uv cannot (its own index settings are not pip's), pip does.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# Each test run gets its own DDS domain and log directory (see test/conftest.py), so the
# suite runs on PYTEST_WORKERS processes (pytest-xdist), a test file to each in turn.
PYTEST_ARGS ?=
PYTEST_WORKERS ?= 2

.PHONY: run test lint bench firmware clean .venv

.venv: $(STAMP)

# Interface packages with no wheel on PyPI, built from vendor/ into the venv (tf2_msgs).
VENDORED := $(wildcard vendor/*/CMakeLists.txt vendor/*/package.xml vendor/*/msg/*.msg) vendor/build_interfaces.sh

$(STAMP): requirements.lock setup.py setup.cfg package.xml $(VENDORED)
	@$(PYTHON) -c 'import sys; assert sys.version_info[:2] == (3, 11), "quadfloat_ros needs Python 3.11 (the ROS 2 Kilted wheels are cp311); found " + sys.version.split()[0]'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --disable-pip-version-check "$$(grep '^uv==' requirements.lock)"
	$(BIN)/uv pip install --quiet --python $(BIN)/python --compile-bytecode -r requirements.lock \
		&& $(BIN)/uv pip install --quiet --python $(BIN)/python --no-deps -e . \
		|| { echo 'make .venv: uv could not install the requirements; pip does it instead' >&2; \
		     $(BIN)/pip install --quiet --disable-pip-version-check -r requirements.lock \
		     && $(BIN)/pip install --quiet --disable-pip-version-check --no-deps -e .; }
	@mkdir -p build/vendor
	vendor/build_interfaces.sh $(VENV) build/vendor
	@touch $(STAMP)

# The main job: the paper's experiments on the simulated vehicle (a fresh out/paper each run),
# each run's nodes in one process (the lockstep results are those of a process per node),
# two runs at once (the same results, byte for byte).
run: $(STAMP)
	rm -rf out/paper
	$(BIN)/quadfloat paper --out out/paper --single-process --jobs 2

test: lint
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile $(PYTEST_ARGS)

# Lint and format check (ruff, ruff.toml) and types (mypy, setup.cfg [mypy]); part of make test.
lint: $(STAMP)
	$(BIN)/ruff check --quiet --no-cache .
	$(BIN)/ruff format --check --quiet --no-cache .
	$(BIN)/mypy

# The Teensy 3.6 firmware cross-compiled with Debian's gcc-arm-none-eabi and the pinned core
# in ../shared/vendor/teensy (or $$QF_TEENSY_VENDOR): flash and RAM use; skips, saying why,
# where either is missing; a warning in our own firmware files fails it.
firmware: $(STAMP)
	$(BIN)/python -m quadfloat_ros.bridge.firmware_build --out build/firmware

bench: $(STAMP)
	$(BIN)/python bench/bench_model.py

clean:
	rm -rf $(VENV) build install log out
