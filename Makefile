# Build-time code generation. `cargo build` never needs any of this: the
# generated C is committed under generated/.
#
#   make codegen           regenerate generated/ from codegen/models/*.toml
#   make check-generated   fail if generated/ is stale (AM_OVERWRITE_GENERATED=1 rewrites it)
#   make test              every test: the Rust workspace and the code generator

PYTHON ?= python3
VENV := codegen/.venv
VENV_PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
AMGEN := cd codegen && ../$(VENV_PY) -m amgen

.PHONY: codegen check-generated test test-codegen venv clean-venv

codegen: $(STAMP)
	$(AMGEN) generate

check-generated: $(STAMP)
	$(AMGEN) check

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
