# The fracture viewer (viewer/: three.js and Rapier, bundled by esbuild into
# service/cleave/api/static/viewer, which is committed and ships in the Python package).
# Set-up runs `npm ci` in viewer/ when package.json or package-lock.json change, and
# installs Debian's chromium when /usr/bin/chromium is missing
# (viewer/scripts/install-chromium.sh: apt-get, as root). tests/viewer (run by `make unit`)
# drive that Chromium with Playwright against a real `cleave serve`, and check that the
# committed bundle is a fresh build of the sources. `viewer-check` type-checks the sources
# (tsc, against the TypeScript client's declarations: needs its build from
# mk/typescript.mk). After editing viewer/src, run `make viewer-build` and commit the bundle.

VIEWER_DIR       := viewer
VIEWER_INSTALLED := $(VIEWER_DIR)/node_modules/.cleave-installed
CHROMIUM         ?= /usr/bin/chromium

.PHONY: viewer-build viewer-check viewer-test chromium
test-setup: $(VIEWER_INSTALLED) chromium

$(VIEWER_INSTALLED): $(VIEWER_DIR)/package.json $(VIEWER_DIR)/package-lock.json
	@command -v npm >/dev/null 2>&1 || { echo "viewer: npm (Node 20+) is needed to build $(VIEWER_DIR)" >&2; exit 1; }
	cd $(VIEWER_DIR) && npm ci --no-audit --no-fund --silent
	touch $@

chromium:
	@test -x $(CHROMIUM) || CHROMIUM=$(CHROMIUM) sh $(VIEWER_DIR)/scripts/install-chromium.sh

viewer-build: $(VIEWER_INSTALLED)
	cd $(VIEWER_DIR) && npm run --silent build

CHECKS += viewer-check

viewer-check: test-setup
	cd $(VIEWER_DIR) && npm run --silent check

viewer-test: test-setup
	$(BIN)/pytest tests/viewer -q
