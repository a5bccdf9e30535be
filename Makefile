# Build-time code generation. `cargo build` never needs any of this: the
# generated C, its Rust data and the C header are committed.
#
#   make codegen           regenerate generated/, the model features of estimator/Cargo.toml
#                          and capi/include/am.h from codegen/models/*.toml
#   make check-generated   fail if any of them is stale (AM_OVERWRITE_GENERATED=1 rewrites generated/)
#   make test              every test: the Rust workspace and the code generator

PYTHON ?= python3
VENV := codegen/.venv
VENV_PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
AMGEN := cd codegen && ../$(VENV_PY) -m amgen

.PHONY: codegen check-generated test test-codegen venv clean-venv

# The header writer needs no generated C (it builds the estimator with no model).
HEADER := cargo run --quiet --release -p am-header --

codegen: $(STAMP)
	$(AMGEN) generate
	$(HEADER)

check-generated: $(STAMP)
	$(AMGEN) check
	$(HEADER) --check

test: test-codegen
	cargo test --workspace --release

test-codegen: $(STAMP)
	cd codegen && ../$(VENV_PY) -m unittest discover -s tests -t .

venv: $(STAMP)

# The virtual environment holds exactly the versions pinned in requirements.txt.
$(STAMP): codegen/requirements.txt
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(VENV_PY) -m pip install --quiet --disable-pip-version-check -r codegen/requirements.txt
	touch $@

clean-venv:
	rm -rf $(VENV)
