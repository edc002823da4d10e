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
pkg_check_modules(matio REQUIRED IMPORTED_TARGET matio)  # --format mat (io/output.hpp)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
option(REHAB_PYTHON "Build the Python bindings (python/, pybind11)" ON)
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
# The library, exported as rehab::rehab (find_package(rehab CONFIG), docs/LIBRARY.md). Static,
# and position independent so that the Python module (a shared object) can link it. No path of
# this tree is compiled in: devices are found at run time relative to the binary
# (core/resources.hpp), and __FILE__ names paths relative to the tree.
add_library(rehab_lib STATIC ${REHAB_SOURCES} ${CMAKE_BINARY_DIR}/generated/version.cpp)
add_library(rehab::rehab ALIAS rehab_lib)
set_target_properties(rehab_lib PROPERTIES OUTPUT_NAME rehab EXPORT_NAME rehab
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(rehab_lib PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(rehab_lib PUBLIC Eigen3::Eigen mujoco::mujoco nlohmann_json::nlohmann_json
  yaml-cpp Ceres::ceres SQLite::SQLite3 orocos-kdl PRIVATE PkgConfig::matio)
set(REHAB_PREFIX_MAP -ffile-prefix-map=${CMAKE_SOURCE_DIR}/=
  -ffile-prefix-map=${CMAKE_BINARY_DIR}/=)
target_compile_options(rehab_lib PRIVATE ${REHAB_WARNINGS} ${REHAB_PREFIX_MAP})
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

# The subcommands as a library (rehab::cli::run, apps/rehab/cli.hpp): the binary's main and the
# Python module drive the same command code, so both print the same JSON.
file(GLOB REHAB_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/apps/rehab/*.cpp)
list(FILTER REHAB_CLI_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
add_library(rehab_cli STATIC ${REHAB_CLI_SOURCES})
set_target_properties(rehab_cli PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(rehab_cli PUBLIC ${CMAKE_SOURCE_DIR}/apps/rehab)
target_link_libraries(rehab_cli PUBLIC rehab_lib CLI11::CLI11)
target_compile_options(rehab_cli PRIVATE ${REHAB_WARNINGS} ${REHAB_PREFIX_MAP})
target_precompile_headers(rehab_cli PRIVATE ${REHAB_PCH} <CLI/CLI.hpp> <iostream>)

add_executable(rehab ${CMAKE_SOURCE_DIR}/apps/rehab/main.cpp)
target_link_libraries(rehab PRIVATE rehab_cli)
target_compile_options(rehab PRIVATE ${REHAB_WARNINGS} ${REHAB_PREFIX_MAP})

# The build tree has the installed layout: bin/rehab finds share/rehab/devices beside it.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/rehab)
file(CREATE_LINK ${CMAKE_SOURCE_DIR}/devices ${CMAKE_BINARY_DIR}/share/rehab/devices SYMBOLIC)

# cmake --install build --prefix P: P/bin/rehab, P/lib/librehab.a, P/include/rehab,
# P/share/rehab/devices, P/share/doc/rehab, P/lib/cmake/rehab (docs/LIBRARY.md).
install(TARGETS rehab RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS rehab_lib EXPORT rehabTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/include/rehab DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/devices/ DESTINATION ${CMAKE_INSTALL_DATADIR}/rehab/devices)
# The console's page as `vite build` wrote it into the build tree (rehab serve finds it there).
install(DIRECTORY ${CMAKE_BINARY_DIR}/share/rehab/web/ DESTINATION ${CMAKE_INSTALL_DATADIR}/rehab/web)
install(FILES ${CMAKE_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})
set(REHAB_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/rehab)
install(EXPORT rehabTargets NAMESPACE rehab:: DESTINATION ${REHAB_CMAKE_DIR})
configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/rehabConfig.cmake.in
  ${CMAKE_BINARY_DIR}/generated/rehabConfig.cmake INSTALL_DESTINATION ${REHAB_CMAKE_DIR}
  PATH_VARS CMAKE_INSTALL_DATADIR)
# 0.x: a minor version may change the API.
write_basic_package_version_file(${CMAKE_BINARY_DIR}/generated/rehabConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/generated/rehabConfig.cmake
  ${CMAKE_BINARY_DIR}/generated/rehabConfigVersion.cmake DESTINATION ${REHAB_CMAKE_DIR})

enable_testing()
include(GoogleTest)
file(GLOB_RECURSE REHAB_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/*.cpp)
list(FILTER REHAB_TEST_SOURCES EXCLUDE REGEX ".*/alloc_counter\\.cpp$")
add_executable(rehab_tests ${REHAB_TEST_SOURCES} ${CMAKE_SOURCE_DIR}/tests/alloc_counter.cpp)
target_link_libraries(rehab_tests PRIVATE rehab_lib GTest::gtest GTest::gtest_main
  PkgConfig::matio)
target_compile_options(rehab_tests PRIVATE ${REHAB_WARNINGS})
target_compile_definitions(rehab_tests PRIVATE
  REHAB_DEVICES_DIR="${CMAKE_SOURCE_DIR}/devices"
  REHAB_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
  REHAB_CLI_PATH="$<TARGET_FILE:rehab>")
add_dependencies(rehab_tests rehab)
set_source_files_properties(${CMAKE_SOURCE_DIR}/tests/console/test_server.cpp PROPERTIES
  COMPILE_OPTIONS "${HTTPLIB_CFLAGS}" SKIP_PRECOMPILE_HEADERS ON)
target_precompile_headers(rehab_tests PRIVATE ${REHAB_PCH} <gtest/gtest.h>)
# The UDP transport's tests run a sim-server thread at the control rate against a 50 ms
# watchdog: beside another test on a 2-core machine, a thread starved for 80 ms trips it (a
# clean-clone CI did, 2026-12-22). They run alone (RUN_SERIAL; the filter also takes the CLI's
# runs across the transport, UdpTransportCli.*), their limits unchanged.
gtest_discover_tests(rehab_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-UdpTransport*")
gtest_discover_tests(rehab_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "UdpTransport*"
  PROPERTIES RUN_SERIAL TRUE)

file(GLOB REHAB_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.cpp)
add_executable(rehab_bench ${REHAB_BENCH_SOURCES})
target_link_libraries(rehab_bench PRIVATE rehab_lib benchmark::benchmark benchmark::benchmark_main)
target_compile_options(rehab_bench PRIVATE ${REHAB_WARNINGS})

# The Python package (python/, docs/LIBRARY.md) and the out-of-tree example's install test.
if(REHAB_PYTHON)
  # CMake's own files of python/ go to build/python-cmake; build/python is the package tree alone.
  add_subdirectory(python ${CMAKE_BINARY_DIR}/python-cmake)
endif()
add_test(NAME install.example_and_relocated_cli
  COMMAND ${CMAKE_SOURCE_DIR}/examples/test_install.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(install.example_and_relocated_cli PROPERTIES TIMEOUT 300)

# The therapist console's page (web/, docs/CONSOLE.md): `npm ci` when web/package-lock.json
# changed (a stamp file), then the TypeScript check and `vite build` into share/rehab/web of the
# build tree, where `rehab serve` finds it beside bin/ (the install layout as well).
find_program(REHAB_NPM npm REQUIRED)
find_program(REHAB_NODE node REQUIRED)
set(REHAB_WEB_DIR ${CMAKE_SOURCE_DIR}/web)
set(REHAB_WEB_OUT ${CMAKE_BINARY_DIR}/share/rehab/web)
set(REHAB_NPM_STAMP ${CMAKE_BINARY_DIR}/web-npm-ci.stamp)
file(GLOB_RECURSE REHAB_WEB_SOURCES CONFIGURE_DEPENDS ${REHAB_WEB_DIR}/src/* ${REHAB_WEB_DIR}/public/*)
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
