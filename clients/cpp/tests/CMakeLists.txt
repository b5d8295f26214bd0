# Unit tests of the frame parser, the installed CMake package (a consumer project built with
# find_package(cleave) against a temporary install prefix), then integration tests against a
# real server that the `server.start` fixture launches (tests/server.sh) and `server.stop`
# stops.

set(CLEAVE_SERVE_BIN "${CLEAVE_REPO}/.venv/bin/cleave" CACHE FILEPATH
    "The cleave command the integration tests serve with")
if(DEFINED ENV{CLEAVE_MESHES})
  set(_cleave_meshes "$ENV{CLEAVE_MESHES}")
else()
  get_filename_component(_cleave_meshes "${CLEAVE_REPO}/../shared/meshes" ABSOLUTE)
endif()
set(CLEAVE_MESHES "${_cleave_meshes}" CACHE PATH "The shared test meshes (spot.obj)")
set(CLEAVE_TEST_KEY "cpp-test-key")
set(CLEAVE_SERVER_STATE "${CMAKE_CURRENT_BINARY_DIR}/server")
set(CLEAVE_SERVER_SH "${CMAKE_CURRENT_SOURCE_DIR}/server.sh")

add_executable(frames_test frames_test.cpp)
target_link_libraries(frames_test PRIVATE cleave::client CURL::libcurl)
target_compile_options(frames_test PRIVATE ${CLEAVE_WARNINGS})

add_executable(client_test client_test.cpp)
target_link_libraries(client_test PRIVATE cleave::client)
target_compile_options(client_test PRIVATE ${CLEAVE_WARNINGS})

add_test(NAME frames COMMAND frames_test)

# `cmake --install` into a fresh prefix, then configure, build and run tests/consumer (which
# only says find_package(cleave)) against it. Lists travel with '|' for ';'.
string(REPLACE ";" "|" _cleave_prefix_path "${CMAKE_PREFIX_PATH}")
add_test(NAME package
         COMMAND "${CMAKE_COMMAND}"
                 "-DCLEAVE_BUILD_DIR=${PROJECT_BINARY_DIR}"
                 "-DCLEAVE_CONFIG=$<CONFIG>"
                 "-DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer"
                 "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package"
                 "-DGENERATOR=${CMAKE_GENERATOR}"
                 "-DCXX_COMPILER=${CMAKE_CXX_COMPILER}"
                 "-DDEPS_PREFIX_PATH=${_cleave_prefix_path}"
                 -P "${CMAKE_CURRENT_SOURCE_DIR}/package_test.cmake")
set_tests_properties(package PROPERTIES TIMEOUT 300)

add_test(NAME server.start
         COMMAND sh "${CLEAVE_SERVER_SH}" start "${CLEAVE_SERVER_STATE}" "${CLEAVE_SERVE_BIN}"
                 "${CLEAVE_TEST_KEY}")
set_tests_properties(server.start PROPERTIES FIXTURES_SETUP cleave_server TIMEOUT 240)
add_test(NAME server.stop COMMAND sh "${CLEAVE_SERVER_SH}" stop "${CLEAVE_SERVER_STATE}")
set_tests_properties(server.stop PROPERTIES FIXTURES_CLEANUP cleave_server TIMEOUT 60)

add_test(NAME client
         COMMAND sh "${CLEAVE_SERVER_SH}" run "${CLEAVE_SERVER_STATE}" $<TARGET_FILE:client_test>
                 "${CLEAVE_TEST_KEY}" "${CLEAVE_MESHES}")
add_test(NAME example
         COMMAND sh "${CLEAVE_SERVER_SH}" run "${CLEAVE_SERVER_STATE}"
                 --needs "${CLEAVE_MESHES}/spot.obj" $<TARGET_FILE:fracture_example> "${CLEAVE_TEST_KEY}" "${CLEAVE_MESHES}/spot.obj")
add_test(NAME game_loop_example
         COMMAND sh "${CLEAVE_SERVER_SH}" run "${CLEAVE_SERVER_STATE}"
                 $<TARGET_FILE:game_loop_example> "${CLEAVE_TEST_KEY}" sample)
add_test(NAME contract
         COMMAND sh "${CLEAVE_SERVER_SH}" run "${CLEAVE_SERVER_STATE}"
                 --needs "${CLEAVE_MESHES}/spot.obj" $<TARGET_FILE:cleave_contract> "${CLEAVE_TEST_KEY}" "${CLEAVE_MESHES}/spot.obj")
set_tests_properties(client example game_loop_example contract PROPERTIES
                     FIXTURES_REQUIRED cleave_server TIMEOUT 600 RESOURCE_LOCK cleave_server)
set_tests_properties(client example contract PROPERTIES SKIP_RETURN_CODE 77)
