# The C++ client (clients/cpp, C++17, CMake). Set-up fetches its build dependencies
# (libcurl headers and nlohmann/json: pinned Debian packages unpacked into .tools/debian by
# clients/cpp/scripts/fetch-deps.sh, without root; nothing when already there), then
# configures clients/cpp/build with CMAKE_PREFIX_PATH at that tree, so CMake's
# find_package(CURL) and find_package(nlohmann_json) find them (CMake downloads nothing),
# and builds it every time (CMake's own dependency tracking: quick when up to date), so
# tests/contract finds clients/cpp/build/cleave_contract. `cpp-test` runs its ctest suite:
# frame-parser unit tests, the installed package (a consumer project built with
# find_package(cleave)), then the client, the examples and the contract program against a
# real server the suite starts (.venv/bin/cleave serve) and stops.

CPP_DIR   := clients/cpp
CPP_BUILD := $(CPP_DIR)/build
CPP_DEPS  := $(abspath .tools/debian)

.PHONY: cpp-build cpp-test
test-setup: cpp-build

cpp-build:
	sh $(CPP_DIR)/scripts/fetch-deps.sh $(CPP_DEPS)
	cmake -S $(CPP_DIR) -B $(CPP_BUILD) -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=$(CPP_DEPS)/usr >/dev/null
	cmake --build $(CPP_BUILD) -j2

CHECKS += cpp-test

cpp-test: test-setup
	ctest --test-dir $(CPP_BUILD) --output-on-failure
