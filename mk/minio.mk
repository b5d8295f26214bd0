# The S3 store's tests (tests/store) run against a real MinIO server on 127.0.0.1, built
# once from the Go module proxy into .tools/bin (several minutes; reused when present).
# The tests themselves run in `make unit`; without the binary they fail, naming `make test-setup`.
MINIO := .tools/bin/minio
test-setup: $(MINIO)
$(MINIO):
	sh scripts/install-minio.sh
