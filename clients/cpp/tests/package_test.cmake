# ctest `package`: the installed CMake package works for a consumer.
#
#   cmake -DCLEAVE_BUILD_DIR=... -DCLEAVE_CONFIG=... -DCONSUMER_SOURCE=... -DWORK_DIR=...
#         -DGENERATOR=... -DCXX_COMPILER=... -DDEPS_PREFIX_PATH=a|b -P package_test.cmake
#
# Installs the built client into WORK_DIR/prefix (emptied first), configures
# CONSUMER_SOURCE with CMAKE_PREFIX_PATH = that prefix + the dependencies' prefixes, builds
# it and runs the program. Any failing step fails the test with the step's output.
cmake_minimum_required(VERSION 3.16)

function(step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "${what}: ok")
  set(STEP_OUTPUT "${out}" PARENT_SCOPE)
endfunction()

set(prefix "${WORK_DIR}/prefix")
set(build "${WORK_DIR}/consumer")
file(REMOVE_RECURSE "${WORK_DIR}")
string(REPLACE "|" ";" deps "${DEPS_PREFIX_PATH}")
set(config "${CLEAVE_CONFIG}")
if(NOT config)
  set(config Release)
endif()

step("install into ${prefix}"
     "${CMAKE_COMMAND}" --install "${CLEAVE_BUILD_DIR}" --prefix "${prefix}" --config "${config}")
foreach(file include/cleave/client.hpp lib/cmake/cleave/cleaveConfig.cmake
             lib/cmake/cleave/cleaveConfigVersion.cmake lib/cmake/cleave/cleaveTargets.cmake)
  string(REPLACE "lib/" "lib*/" pattern "${file}")
  file(GLOB found "${prefix}/${file}" "${prefix}/${pattern}")
  if(NOT found)
    message(FATAL_ERROR "the install has no ${file}")
  endif()
endforeach()

string(REPLACE ";" "\\;" prefix_path "${prefix};${deps}")
step("configure the consumer"
     "${CMAKE_COMMAND}" -S "${CONSUMER_SOURCE}" -B "${build}" -G "${GENERATOR}"
     "-DCMAKE_CXX_COMPILER=${CXX_COMPILER}" "-DCMAKE_BUILD_TYPE=${config}"
     "-DCMAKE_PREFIX_PATH=${prefix_path}" -DCMAKE_FIND_PACKAGE_NO_PACKAGE_REGISTRY=ON)
# The package came from the install, not from the build tree's export.
file(STRINGS "${build}/CMakeCache.txt" cleave_dir REGEX "^cleave_DIR:")
if(NOT cleave_dir MATCHES "${prefix}/")
  message(FATAL_ERROR "find_package(cleave) did not use the install: ${cleave_dir}")
endif()
step("build the consumer" "${CMAKE_COMMAND}" --build "${build}" --config "${config}")

file(GLOB_RECURSE program "${build}/cleave_consumer" "${build}/cleave_consumer.exe")
if(NOT program)
  message(FATAL_ERROR "the consumer build made no cleave_consumer")
endif()
list(GET program 0 program)
step("run the consumer" "${program}")
message(STATUS "${STEP_OUTPUT}")
if(NOT STEP_OUTPUT MATCHES "cleave 0\\.1\\.0 consumer ok")
  message(FATAL_ERROR "unexpected consumer output: ${STEP_OUTPUT}")
endif()
