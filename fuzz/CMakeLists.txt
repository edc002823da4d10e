# Standalone fuzz build (see fuzz/README.md): the library's sources compiled with clang, ASan and
# UBSan and libFuzzer's coverage instrumentation, and one libFuzzer binary per target.
#   CC=clang CXX=clang++ cmake -S fuzz -B build-fuzz && cmake --build build-fuzz
cmake_minimum_required(VERSION 3.20)
project(rehab_fuzz VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz build needs clang (configure with CXX=clang++)")
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
# Our flags only (no -O2/-O3 or NDEBUG from the build type).
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "")

get_filename_component(REHAB_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(mujoco REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Ceres REQUIRED)
find_package(SQLite3 REQUIRED)

set(REHAB_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined
  -fno-omit-frame-pointer -g -O1)

execute_process(COMMAND git describe --always --dirty
  WORKING_DIRECTORY ${REHAB_ROOT} OUTPUT_VARIABLE REHAB_GIT_VERSION
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT REHAB_GIT_VERSION)
  set(REHAB_GIT_VERSION "unknown")
endif()
configure_file(${REHAB_ROOT}/cmake/version.cpp.in ${CMAKE_BINARY_DIR}/generated/version.cpp)

# The sources of rehab_lib in the main CMakeLists.txt that the two targets link (the device
# loader, the calibration readers and what they reach, found from the main build's objects),
# instrumented for coverage so that libFuzzer is guided by the loaders' branches. Everything else
# (the other experiments, the controllers and estimators the readers do not reach, the transport,
# the session store) would only cost CI time under the sanitizers. A source the loaders come to
# need fails the link here, loudly: add it to this list.
set(REHAB_FUZZ_SOURCE_PATHS
  src/control/controller.cpp
  src/control/joint_control.cpp
  src/core/error.cpp
  src/core/number_text.cpp
  src/core/params.cpp
  src/core/resources.cpp
  src/core/schema.cpp
  src/core/trial_log.cpp
  src/core/yaml.cpp
  src/estimation/disturbance_observer.cpp
  src/estimation/filters.cpp
  src/estimation/force_from_current.cpp
  src/experiments/ugurlu/exo.cpp
  src/experiments/zollo/calibration.cpp
  src/experiments/zollo/calibration_force.cpp
  src/experiments/zollo/calibration_friction.cpp
  src/experiments/zollo/calibration_internal.cpp
  src/human/subject.cpp
  src/human/wearer.cpp
  src/identification/least_squares.cpp
  src/identification/ramp_friction.cpp
  src/identification/statistics.cpp
  src/io/calibration_unit.cpp
  src/io/json_record.cpp
  src/io/output.cpp
  src/io/process.cpp
  src/model/device.cpp
  src/model/device_schema.cpp
  src/model/mujoco_util.cpp
  src/model/robot_model.cpp
  src/model/two_link_arm.cpp
  src/runtime/control_tick.cpp
  src/runtime/safety.cpp
  src/sim/friction.cpp
  src/sim/plant_truth.cpp
  src/sim/simulated_robot.cpp
  src/task/exercise.cpp
  src/task/runner.cpp
  src/task/trajectory.cpp)
list(TRANSFORM REHAB_FUZZ_SOURCE_PATHS PREPEND ${REHAB_ROOT}/ OUTPUT_VARIABLE REHAB_SOURCES)
add_library(rehab_fuzz_lib STATIC ${REHAB_SOURCES} ${CMAKE_BINARY_DIR}/generated/version.cpp)
target_include_directories(rehab_fuzz_lib PUBLIC ${REHAB_ROOT}/include)
target_link_libraries(rehab_fuzz_lib PUBLIC Eigen3::Eigen mujoco::mujoco SQLite::SQLite3
  nlohmann_json::nlohmann_json yaml-cpp Ceres::ceres)
target_compile_options(rehab_fuzz_lib PUBLIC ${REHAB_SANITIZE} PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(rehab_fuzz_lib PUBLIC -fsanitize=address,undefined)
target_compile_definitions(rehab_fuzz_lib PUBLIC REHAB_DEVICES_DIR="${REHAB_ROOT}/devices")
# The third-party headers every file parses, once (as in the main build).
target_precompile_headers(rehab_fuzz_lib PRIVATE <Eigen/Dense> <nlohmann/json.hpp> <algorithm>
  <cmath> <functional> <map> <memory> <string> <vector>)

foreach(target fuzz_device fuzz_calibration)
  add_executable(${target} ${CMAKE_CURRENT_SOURCE_DIR}/${target}.cpp)
  target_link_libraries(${target} PRIVATE rehab_fuzz_lib)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
