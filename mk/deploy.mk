# Deployment (docker/ and the Helm chart in docker/helm/cleave): `deploy-check` lints the
# Dockerfile (hadolint), lints the chart (helm lint) and validates its rendered manifests
# (helm template, default and scaled-out values) with kubernetes-validate; all offline.
# hadolint and kubernetes-validate are pinned Python packages (constraints.txt); helm is
# built from the Go module proxy into .tools/bin once (reused while present).

HELM_VERSION := v4.3.2
HELM := .tools/bin/helm

test-setup: $(HELM)

$(HELM):
	@command -v go >/dev/null 2>&1 || { echo "deploy: go is needed to build helm into $(HELM)" >&2; exit 1; }
	@echo "deploy: building helm $(HELM_VERSION) into $(HELM) (once)"
	mkdir -p $(dir $(HELM))
	GOBIN=$(abspath $(dir $(HELM))) CGO_ENABLED=0 go install helm.sh/helm/v4/cmd/helm@$(HELM_VERSION)

.PHONY: deploy-check
CHECKS += deploy-check

deploy-check: test-setup
	BIN=$(BIN) HELM=$(HELM) bash docker/check.sh

# The image, built and run here without a Docker daemon (docs/deploy.md, "Build and run
# the image without Docker"): `image-tools` installs buildah, runc and mmdebstrap (pinned
# Debian packages, apt-get); `image-build` builds docker/Dockerfile with buildah on a base
# made from Debian packages (cached in .tools/image; layers cached too, so a re-run with
# unchanged sources takes seconds); `image-test` runs the image with runc, non-root and
# read-only, and checks /healthz, the README's curl and a restart on the same volumes.
.PHONY: image-tools image-build image-test
test-setup: image-tools

image-tools:
	sh docker/image/install-tools.sh

image-build: image-tools
	BIN=$(abspath $(BIN)) sh docker/image/build.sh

# Building the image from Debian packages takes ~10 minutes: a documented long check
# (`make test-all`), not part of the default `make test`.
LONG_CHECKS += image-test

image-test: setup image-build
	$(BIN)/pytest tests/deploy/image_checks.py -q -s
