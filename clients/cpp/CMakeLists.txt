cmake_minimum_required(VERSION 3.16)
project(cleave_client VERSION 0.1.0 LANGUAGES CXX)

# The Cleave C++ client: library, example, contract program and tests.
#   cmake -S clients/cpp -B clients/cpp/build -DCMAKE_BUILD_TYPE=Release
#   cmake --build clients/cpp/build -j2 && ctest --test-dir clients/cpp/build

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

get_filename_component(CLEAVE_REPO "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
set(CLEAVE_DEPS_PREFIX "${CLEAVE_REPO}/.tools/debian" CACHE PATH
    "Where scripts/fetch-deps.sh unpacks the Debian dev packages")
option(CLEAVE_FETCH_DEPS "Run scripts/fetch-deps.sh when a header is missing" ON)
option(CLEAVE_BUILD_TESTS "Build the tests" ON)

# --- dependencies: libcurl headers + nlohmann/json, system-wide or from the prefix -------
set(_cleave_hint_dirs "${CLEAVE_DEPS_PREFIX}/usr/include")
if(CMAKE_LIBRARY_ARCHITECTURE)
  list(APPEND _cleave_hint_dirs "${CLEAVE_DEPS_PREFIX}/usr/include/${CMAKE_LIBRARY_ARCHITECTURE}")
endif()

macro(cleave_find_headers)
  find_path(CLEAVE_CURL_INCLUDE_DIR curl/curl.h HINTS ${_cleave_hint_dirs})
  find_path(CLEAVE_JSON_INCLUDE_DIR nlohmann/json.hpp HINTS ${_cleave_hint_dirs})
endmacro()

cleave_find_headers()
if((NOT CLEAVE_CURL_INCLUDE_DIR OR NOT CLEAVE_JSON_INCLUDE_DIR) AND CLEAVE_FETCH_DEPS)
  message(STATUS "Fetching the C++ client's dependencies (scripts/fetch-deps.sh)")
  execute_process(
    COMMAND sh "${CMAKE_CURRENT_SOURCE_DIR}/scripts/fetch-deps.sh" "${CLEAVE_DEPS_PREFIX}"
    RESULT_VARIABLE _cleave_fetch_rc)
  if(NOT _cleave_fetch_rc EQUAL 0)
    message(FATAL_ERROR "scripts/fetch-deps.sh failed (${_cleave_fetch_rc})")
  endif()
  unset(CLEAVE_CURL_INCLUDE_DIR CACHE)
  unset(CLEAVE_JSON_INCLUDE_DIR CACHE)
  cleave_find_headers()
endif()
if(NOT CLEAVE_CURL_INCLUDE_DIR)
  message(FATAL_ERROR "curl/curl.h not found: run clients/cpp/scripts/fetch-deps.sh")
endif()
if(NOT CLEAVE_JSON_INCLUDE_DIR)
  message(FATAL_ERROR "nlohmann/json.hpp not found: run clients/cpp/scripts/fetch-deps.sh")
endif()

# The system's libcurl (libcurl.so from a system-wide dev package, else the runtime
# libcurl.so.4 itself; the unpacked dev package's libcurl.so is a symlink to it).
find_library(CLEAVE_CURL_LIBRARY NAMES curl libcurl.so.4)
if(NOT CLEAVE_CURL_LIBRARY)
  message(FATAL_ERROR "libcurl not found (install the libcurl4 package)")
endif()
message(STATUS "libcurl: ${CLEAVE_CURL_LIBRARY} (headers ${CLEAVE_CURL_INCLUDE_DIR})")
message(STATUS "nlohmann/json: ${CLEAVE_JSON_INCLUDE_DIR}")

add_library(cleave_curl INTERFACE)
target_include_directories(cleave_curl SYSTEM INTERFACE "${CLEAVE_CURL_INCLUDE_DIR}")
target_link_libraries(cleave_curl INTERFACE "${CLEAVE_CURL_LIBRARY}")
add_library(cleave_json INTERFACE)
target_include_directories(cleave_json SYSTEM INTERFACE "${CLEAVE_JSON_INCLUDE_DIR}")

set(CLEAVE_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)

# --- the library ---------------------------------------------------------------------------
add_library(cleave_client
  src/frames.cpp
  src/errors.cpp
  src/http.cpp
  src/client.cpp
  src/stream.cpp)
add_library(cleave::client ALIAS cleave_client)
target_include_directories(cleave_client PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>")
target_link_libraries(cleave_client PUBLIC cleave_json PRIVATE cleave_curl)
target_compile_options(cleave_client PRIVATE ${CLEAVE_WARNINGS})

# --- programs --------------------------------------------------------------------------------
add_executable(fracture_example examples/fracture_example.cpp)
target_link_libraries(fracture_example PRIVATE cleave_client)
target_compile_options(fracture_example PRIVATE ${CLEAVE_WARNINGS})

add_executable(game_loop_example examples/game_loop_example.cpp)
target_link_libraries(game_loop_example PRIVATE cleave_client)
target_compile_options(game_loop_example PRIVATE ${CLEAVE_WARNINGS})

# The shared contract scenario (tests/contract/SCENARIO.md); run by tests/contract.
add_executable(cleave_contract tools/contract.cpp)
target_link_libraries(cleave_contract PRIVATE cleave_client)
target_compile_options(cleave_contract PRIVATE ${CLEAVE_WARNINGS})

# --- tests ------------------------------------------------------------------------------------
if(CLEAVE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
