cmake_minimum_required(VERSION 3.16)
project(cleave VERSION 0.1.0 LANGUAGES CXX)

# The Cleave C++ client: library, examples, contract program and tests; installs and
# exports the CMake package `cleave` (find_package(cleave) -> target cleave::client).
#   clients/cpp/scripts/fetch-deps.sh        # set-up: the build dependencies
#   cmake -S clients/cpp -B clients/cpp/build -DCMAKE_PREFIX_PATH=$PWD/.tools/debian/usr
#   cmake --build clients/cpp/build -j2 && ctest --test-dir clients/cpp/build
#   cmake --install clients/cpp/build --prefix /opt/cleave

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

get_filename_component(CLEAVE_REPO "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
option(CLEAVE_BUILD_TESTS "Build the tests" ON)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# --- dependencies: CMake's own find modules / package configs, nothing downloaded here --
# System-wide (apt-get install libcurl4-openssl-dev nlohmann-json3-dev) or in a prefix on
# CMAKE_PREFIX_PATH (scripts/fetch-deps.sh unpacks both into <repo>/.tools/debian/usr).
set(_cleave_deps_hint "install libcurl4-openssl-dev and nlohmann-json3-dev, or run \
clients/cpp/scripts/fetch-deps.sh and configure with \
-DCMAKE_PREFIX_PATH=${CLEAVE_REPO}/.tools/debian/usr")
find_package(CURL)
if(NOT CURL_FOUND)
  message(FATAL_ERROR "libcurl (headers and library) not found: ${_cleave_deps_hint}")
endif()
find_package(nlohmann_json 3.2)
if(NOT nlohmann_json_FOUND)
  message(FATAL_ERROR "nlohmann_json not found: ${_cleave_deps_hint}")
endif()
message(STATUS "libcurl ${CURL_VERSION_STRING}: ${CURL_LIBRARIES} (headers ${CURL_INCLUDE_DIRS})")
message(STATUS "nlohmann_json ${nlohmann_json_VERSION}: ${nlohmann_json_DIR}")

set(CLEAVE_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)

# --- the library ---------------------------------------------------------------------------
add_library(cleave_client
  src/frames.cpp
  src/errors.cpp
  src/http.cpp
  src/client.cpp
  src/stream.cpp)
add_library(cleave::client ALIAS cleave_client)
set_target_properties(cleave_client PROPERTIES
  EXPORT_NAME client
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(cleave_client PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>"
  "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_compile_features(cleave_client PUBLIC cxx_std_17)
# nlohmann/json is in the public headers; libcurl stays private (a link-only dependency
# of the static library).
target_link_libraries(cleave_client PUBLIC nlohmann_json::nlohmann_json PRIVATE CURL::libcurl)
target_compile_options(cleave_client PRIVATE ${CLEAVE_WARNINGS})

# --- the CMake package: install(), export() and cleaveConfig.cmake -----------------------
set(CLEAVE_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/cleave")
if(BUILD_SHARED_LIBS)
  set(CLEAVE_FIND_CURL "")
else()
  set(CLEAVE_FIND_CURL "find_dependency(CURL)")
endif()
install(TARGETS cleave_client EXPORT cleaveTargets
  ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
install(DIRECTORY include/cleave DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
install(EXPORT cleaveTargets NAMESPACE cleave:: DESTINATION "${CLEAVE_CMAKE_DIR}")
# The build tree is a package too (cleave_DIR=<build>), for a consumer that builds beside it.
export(EXPORT cleaveTargets NAMESPACE cleave:: FILE "${CMAKE_CURRENT_BINARY_DIR}/cleaveTargets.cmake")
configure_package_config_file(cmake/cleaveConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/cleaveConfig.cmake"
  INSTALL_DESTINATION "${CLEAVE_CMAKE_DIR}")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/cleaveConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/cleaveConfig.cmake"
              "${CMAKE_CURRENT_BINARY_DIR}/cleaveConfigVersion.cmake"
        DESTINATION "${CLEAVE_CMAKE_DIR}")

# --- programs --------------------------------------------------------------------------------
add_executable(fracture_example examples/fracture_example.cpp)
target_link_libraries(fracture_example PRIVATE cleave::client)
target_compile_options(fracture_example PRIVATE ${CLEAVE_WARNINGS})

add_executable(game_loop_example examples/game_loop_example.cpp)
target_link_libraries(game_loop_example PRIVATE cleave::client)
target_compile_options(game_loop_example PRIVATE ${CLEAVE_WARNINGS})

# The shared contract scenario (tests/contract/SCENARIO.md); run by tests/contract.
add_executable(cleave_contract tools/contract.cpp)
target_link_libraries(cleave_contract PRIVATE cleave::client)
target_compile_options(cleave_contract PRIVATE ${CLEAVE_WARNINGS})

# --- tests ------------------------------------------------------------------------------------
if(CLEAVE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
