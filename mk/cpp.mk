# The C++ client (clients/cpp, C++17, CMake). Set-up fetches its build dependencies
# (libcurl headers and nlohmann/json, pinned Debian packages unpacked into .tools/debian by
# clients/cpp/scripts/fetch-deps.sh; nothing when already there) and builds
# clients/cpp/build every time (CMake's own dependency tracking: quick when up to date), so
# tests/contract finds clients/cpp/build/cleave_contract. `cpp-test` runs its ctest suite:
# frame-parser unit tests, then the client, the examples and the contract program against a
# real server the suite starts (.venv/bin/cleave serve) and stops.

CPP_DIR   := clients/cpp
CPP_BUILD := $(CPP_DIR)/build

.PHONY: cpp-build cpp-test
test-setup: cpp-build

cpp-build:
	sh $(CPP_DIR)/scripts/fetch-deps.sh
	@test -f $(CPP_BUILD)/CMakeCache.txt || cmake -S $(CPP_DIR) -B $(CPP_BUILD) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(CPP_BUILD) -j2

CHECKS += cpp-test

cpp-test: test-setup
	ctest --test-dir $(CPP_BUILD) --output-on-failure
