cmake_minimum_required(VERSION 3.20)
project(rehab VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(mujoco REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(Ceres REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(orocos_kdl REQUIRED)  # the reference chain of model/kdl_chain.hpp (tests, bench)
find_package(PkgConfig REQUIRED)
# The therapist console's HTTP server (console/server.cpp, Debian's libcpp-httplib-dev).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# GCC 12 reports known false positives of -Wrestrict/-Warray-bounds inside libstdc++ and Eigen.
set(REHAB_WARNINGS -Wall -Wextra -Werror -Wno-maybe-uninitialized -Wno-restrict -Wno-array-bounds
  -Wno-stringop-overflow -Wno-stringop-overread)

execute_process(COMMAND git describe --always --dirty
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} OUTPUT_VARIABLE REHAB_GIT_VERSION
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT REHAB_GIT_VERSION)
  set(REHAB_GIT_VERSION "unknown")
endif()

configure_file(${CMAKE_SOURCE_DIR}/cmake/version.cpp.in ${CMAKE_BINARY_DIR}/generated/version.cpp)

include(${CMAKE_SOURCE_DIR}/cmake/check_layers.cmake)

file(GLOB_RECURSE REHAB_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*.cpp)
add_library(rehab_lib STATIC ${REHAB_SOURCES} ${CMAKE_BINARY_DIR}/generated/version.cpp)
target_include_directories(rehab_lib PUBLIC ${CMAKE_SOURCE_DIR}/include)
target_link_libraries(rehab_lib PUBLIC Eigen3::Eigen mujoco::mujoco nlohmann_json::nlohmann_json
  yaml-cpp Ceres::ceres SQLite::SQLite3 orocos-kdl)
target_compile_options(rehab_lib PRIVATE ${REHAB_WARNINGS})
target_compile_definitions(rehab_lib PUBLIC REHAB_DEVICES_DIR="${CMAKE_SOURCE_DIR}/devices")
# httplib's flags (its OpenSSL/zlib/brotli switches) on the one file that includes it, so the rest
# of the library keeps its flags and its precompiled header.
set_source_files_properties(${CMAKE_SOURCE_DIR}/src/console/server.cpp PROPERTIES
  COMPILE_OPTIONS "${HTTPLIB_CFLAGS}" SKIP_PRECOMPILE_HEADERS ON)
target_link_libraries(rehab_lib PUBLIC ${HTTPLIB_LINK_LIBRARIES})
# Precompiled headers: the third-party headers nearly every file parses (Eigen, nlohmann/json,
# CLI11, GoogleTest) are parsed once per target instead of once per file. CLI11 alone costs each
# command's file about 10 s; this keeps CI's build inside its time budget. System headers only,
# so that a change to our own headers does not rebuild the precompiled one.
set(REHAB_PCH <Eigen/Dense> <nlohmann/json.hpp> <algorithm> <cmath> <functional> <map> <memory>
  <string> <vector>)
target_precompile_headers(rehab_lib PRIVATE ${REHAB_PCH})

file(GLOB REHAB_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/apps/rehab/*.cpp)
add_executable(rehab ${REHAB_APP_SOURCES})
target_link_libraries(rehab PRIVATE rehab_lib CLI11::CLI11)
target_compile_options(rehab PRIVATE ${REHAB_WARNINGS})
target_precompile_headers(rehab PRIVATE ${REHAB_PCH} <CLI/CLI.hpp> <iostream>)

enable_testing()
include(GoogleTest)
file(GLOB_RECURSE REHAB_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/*.cpp)
list(FILTER REHAB_TEST_SOURCES EXCLUDE REGEX ".*/alloc_counter\\.cpp$")
add_executable(rehab_tests ${REHAB_TEST_SOURCES} ${CMAKE_SOURCE_DIR}/tests/alloc_counter.cpp)
target_link_libraries(rehab_tests PRIVATE rehab_lib GTest::gtest GTest::gtest_main)
target_compile_options(rehab_tests PRIVATE ${REHAB_WARNINGS})
target_compile_definitions(rehab_tests PRIVATE
  REHAB_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
  REHAB_CLI_PATH="$<TARGET_FILE:rehab>")
add_dependencies(rehab_tests rehab)
set_source_files_properties(${CMAKE_SOURCE_DIR}/tests/console/test_server.cpp PROPERTIES
  COMPILE_OPTIONS "${HTTPLIB_CFLAGS}" SKIP_PRECOMPILE_HEADERS ON)
target_precompile_headers(rehab_tests PRIVATE ${REHAB_PCH} <gtest/gtest.h>)
gtest_discover_tests(rehab_tests DISCOVERY_TIMEOUT 60)

file(GLOB REHAB_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.cpp)
add_executable(rehab_bench ${REHAB_BENCH_SOURCES})
target_link_libraries(rehab_bench PRIVATE rehab_lib benchmark::benchmark benchmark::benchmark_main)
target_compile_options(rehab_bench PRIVATE ${REHAB_WARNINGS})

# The therapist console's page (web/, docs/CONSOLE.md): `npm ci` when web/package-lock.json
# changed (a stamp file), then the TypeScript check and `vite build` into share/rehab/web of the
# build tree, where `rehab serve` finds it beside bin/ (the install layout as well).
find_program(REHAB_NPM npm REQUIRED)
find_program(REHAB_NODE node REQUIRED)
set(REHAB_WEB_DIR ${CMAKE_SOURCE_DIR}/web)
set(REHAB_WEB_OUT ${CMAKE_BINARY_DIR}/share/rehab/web)
set(REHAB_NPM_STAMP ${CMAKE_BINARY_DIR}/web-npm-ci.stamp)
file(GLOB_RECURSE REHAB_WEB_SOURCES CONFIGURE_DEPENDS ${REHAB_WEB_DIR}/src/*)
add_custom_command(OUTPUT ${REHAB_NPM_STAMP}
  COMMAND ${REHAB_NPM} ci --no-audit --no-fund --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${REHAB_NPM_STAMP}
  WORKING_DIRECTORY ${REHAB_WEB_DIR}
  DEPENDS ${REHAB_WEB_DIR}/package.json ${REHAB_WEB_DIR}/package-lock.json
  COMMENT "npm ci (web/package-lock.json changed)" VERBATIM)
add_custom_command(OUTPUT ${REHAB_WEB_OUT}/index.html
  COMMAND ${REHAB_WEB_DIR}/node_modules/.bin/tsc --noEmit -p ${REHAB_WEB_DIR}/tsconfig.json
  COMMAND ${REHAB_WEB_DIR}/node_modules/.bin/vite build --logLevel warn --outDir ${REHAB_WEB_OUT}
    --emptyOutDir
  WORKING_DIRECTORY ${REHAB_WEB_DIR}
  DEPENDS ${REHAB_NPM_STAMP} ${REHAB_WEB_SOURCES} ${REHAB_WEB_DIR}/index.html
    ${REHAB_WEB_DIR}/vite.config.ts ${REHAB_WEB_DIR}/tsconfig.json
  COMMENT "tsc --noEmit and vite build: the console page -> share/rehab/web" VERBATIM)
add_custom_target(web ALL DEPENDS ${REHAB_WEB_OUT}/index.html)

# End-to-end test of the console in headless Chromium (web/e2e/console.e2e.mjs): it starts
# `rehab serve --port 0` with its own database, drives the page and stops the server.
add_test(NAME console_e2e
  COMMAND ${REHAB_NODE} ${REHAB_WEB_DIR}/e2e/console.e2e.mjs --rehab $<TARGET_FILE:rehab>
    --work ${CMAKE_BINARY_DIR}/e2e)
# Alone (RUN_SERIAL): its latency figures are the page's, not those of a browser starved by the
# other tests running beside it; it takes about 25 s.
set_tests_properties(console_e2e PROPERTIES TIMEOUT 240 RUN_SERIAL TRUE)
