# A project that uses the installed client the way a game would (ctest `package`).
cmake_minimum_required(VERSION 3.16)
project(cleave_consumer LANGUAGES CXX)

find_package(cleave 0.1 REQUIRED)

add_executable(cleave_consumer consumer.cpp)
target_link_libraries(cleave_consumer PRIVATE cleave::client)
target_compile_definitions(cleave_consumer PRIVATE "CLEAVE_PACKAGE_VERSION=\"${cleave_VERSION}\"")
