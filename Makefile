# Cleave: the two set-up commands are `make run` (serve) and `make test` (every check).
# Both create the virtualenv and install the pinned dependencies (constraints.txt) first.

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.cleave-installed

.PHONY: setup test-setup run test test-all long-test schemathesis-large lint typecheck unit bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml clients/python/pyproject.toml bench/pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt pip
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[service,dev]'
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e clients/python
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt --no-deps -e bench
	touch $(STAMP)

# numba compiles the kernels on first use and caches them in __pycache__: `cleave warm`
# does it once here (with progress), so that neither the server nor the tests compile.
COMPILED := $(VENV)/.cleave-compiled
KERNEL_SOURCES := $(shell find geometry patterns service -name '*.py' -not -path '*/__pycache__/*')
setup: $(COMPILED)
$(COMPILED): $(STAMP) $(KERNEL_SOURCES)
	$(BIN)/cleave warm
	touch $@

run: setup
	$(BIN)/cleave serve

lint: setup
	$(BIN)/ruff format --check .
	$(BIN)/ruff check .

typecheck: setup
	$(BIN)/mypy

unit: test-setup
	$(BIN)/pytest -n 2 -q -m "not long"

# `setup` is what the service needs (the virtualenv); `test-setup` adds what the tests
# need. Further checks live in mk/*.mk, one file per part (deployment, S3 store, clients):
# each adds its set-up to `test-setup` and its check targets to CHECKS (run by `make test`).
test-setup: setup

CHECKS :=
LONG_CHECKS :=
# Tests marked `long` (minutes each: e.g. the image's bake compiling every kernel afresh).
LONG_CHECKS += long-test
long-test: test-setup
	$(BIN)/pytest -q -m long

# Schemathesis at 120 examples per operation (the default run takes 40).
LONG_CHECKS += schemathesis-large
schemathesis-large: test-setup
	CLEAVE_SCHEMATHESIS_EXAMPLES=120 $(BIN)/pytest -q -s tests/api/test_schemathesis.py

include $(sort $(wildcard mk/*.mk))

test: lint typecheck unit $(CHECKS)

# Everything `test` runs, and the long checks (the container image build and its test).
test-all: test $(LONG_CHECKS)

bench: setup
	$(BIN)/cleave-bench patterns

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache

# The Khronos glTF-Validator for the engine's GLB tests (npm, pinned by its lock file).
VALIDATOR := tools/gltf-validator/node_modules/.cleave-installed
setup: $(VALIDATOR)
$(VALIDATOR): tools/gltf-validator/package.json tools/gltf-validator/package-lock.json
	@if command -v npm >/dev/null 2>&1; then \
		cd tools/gltf-validator && npm ci --no-audit --no-fund --silent && touch node_modules/.cleave-installed; \
	else echo "npm not found: the glTF-Validator tests will install it or skip"; fi

# The Rapier physics check for the engine's physics tests (npm, pinned by its lock file).
PHYSICS_CHECK := tools/physics-check/node_modules/.cleave-installed
setup: $(PHYSICS_CHECK)
$(PHYSICS_CHECK): tools/physics-check/package.json tools/physics-check/package-lock.json
	@if command -v npm >/dev/null 2>&1; then \
		cd tools/physics-check && npm ci --no-audit --no-fund --silent && touch node_modules/.cleave-installed; \
	else echo "npm not found: the physics-check tests will install it or skip"; fi
