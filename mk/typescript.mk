# The TypeScript client (clients/typescript, Node 20, no runtime dependencies). Set-up runs
# `npm ci` when package.json or package-lock.json change and `npm run build` (tsc into
# clients/typescript/dist) when a source changes, so tests/contract finds
# clients/typescript/dist/examples/contract.js. `typescript-test` runs `npm test`: the
# node:test suites, against a real server they start ($(BIN)/cleave serve) and stop.

TS_DIR       := clients/typescript
TS_INSTALLED := $(TS_DIR)/node_modules/.cleave-installed
TS_BUILT     := $(TS_DIR)/dist/.cleave-built
TS_SOURCES   := $(TS_DIR)/tsconfig.json $(wildcard $(TS_DIR)/src/*.ts $(TS_DIR)/test/*.ts $(TS_DIR)/examples/*.ts)

.PHONY: typescript-test
test-setup: $(TS_BUILT)

$(TS_INSTALLED): $(TS_DIR)/package.json $(TS_DIR)/package-lock.json
	@command -v npm >/dev/null 2>&1 || { echo "typescript: npm (Node 20+) is needed to build $(TS_DIR)" >&2; exit 1; }
	cd $(TS_DIR) && npm ci --no-audit --no-fund --silent
	touch $@

$(TS_BUILT): $(TS_INSTALLED) $(TS_SOURCES)
	cd $(TS_DIR) && npm run --silent build
	touch $@

CHECKS += typescript-test

typescript-test: test-setup
	cd $(TS_DIR) && CLEAVE_BIN=$(abspath $(BIN))/cleave CLEAVE_PYTHON=$(abspath $(BIN))/python npm test
