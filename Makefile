# Build-time code generation. `cargo build` never needs any of this: the
# generated C, its Rust data and the C header are committed.
#
#   make codegen           regenerate generated/, the model features of estimator/Cargo.toml
#                          and capi/include/am.h from codegen/models/*.toml
#   make check-generated   fail if any of them is stale (AM_OVERWRITE_GENERATED=1 rewrites generated/)
#   make test              every test: the code generator, the Rust workspace, the flight-log
#                          cross-checks against pyulog and mcap-ros2-support, and the Python
#                          package (built into codegen/.venv, its pytest suite run)

PYTHON ?= python3
VENV := codegen/.venv
VENV_PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# The flight-log cross-checks' pins, installed into the same environment.
LOGS_REQUIREMENTS := cli/tests/python/requirements.txt
LOGS_STAMP := $(VENV)/.installed-logs
# The Python package's build and test tools, in the same environment.
PY_REQUIREMENTS := python/requirements-dev.txt
PY_STAMP := $(VENV)/.installed-python
AMGEN := cd codegen && ../$(VENV_PY) -m amgen

.PHONY: codegen check-generated test test-codegen test-rust test-logs test-python venv test-env clean-venv

# The header writer needs no generated C (it builds the estimator with no model).
HEADER := cargo run --quiet --release -p am-header --

codegen: $(STAMP)
	$(AMGEN) generate
	$(HEADER)

check-generated: $(STAMP)
	$(AMGEN) check
	$(HEADER) --check

test: test-codegen test-rust test-logs test-python

# The whole workspace, the Python binding included though it has no Rust
# tests: its features are then unified with the rest, and maturin's build
# of it (test-python) reuses every crate built here but PyO3's.
test-rust:
	cargo test --workspace --release

# Needs target/release/am, which test-rust builds.
test-logs: $(LOGS_STAMP) test-rust
	AM=target/release/am $(VENV_PY) -m unittest discover -s cli/tests/python -t cli/tests/python

# The package built in release into the venv (maturin reuses test-rust's
# release build of the crates it binds), then its tests.
test-python: $(PY_STAMP) $(LOGS_STAMP) test-rust
	cd python && VIRTUAL_ENV=$(abspath $(VENV)) $(abspath $(VENV))/bin/maturin develop --release --quiet
	AM=target/release/am $(VENV_PY) -m pytest -q python/tests

test-codegen: $(STAMP)
	cd codegen && ../$(VENV_PY) -m unittest discover -s tests -t .

venv: $(STAMP)

# Every Python package `make test` needs: what CI installs while cargo builds.
test-env: $(STAMP) $(LOGS_STAMP) $(PY_STAMP)

# The virtual environment holds exactly the versions pinned in requirements.txt.
$(STAMP): codegen/requirements.txt
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(VENV_PY) -m pip install --quiet --disable-pip-version-check -r codegen/requirements.txt
	touch $@

$(LOGS_STAMP): $(STAMP) $(LOGS_REQUIREMENTS)
	$(VENV_PY) -m pip install --quiet --disable-pip-version-check -r $(LOGS_REQUIREMENTS)
	touch $@

$(PY_STAMP): $(STAMP) $(PY_REQUIREMENTS)
	$(VENV_PY) -m pip install --quiet --disable-pip-version-check -r $(PY_REQUIREMENTS)
	touch $@

clean-venv:
	rm -rf $(VENV)
