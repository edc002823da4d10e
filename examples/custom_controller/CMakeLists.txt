# An out-of-tree project on an installed rehab: a controller of your own on the CBM-Motus.
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/where/rehab/is/installed && cmake --build build
#   REHAB_DEVICE_PATH=/where/rehab/is/installed/share/rehab/devices build/custom_controller
cmake_minimum_required(VERSION 3.20)
project(custom_controller LANGUAGES CXX)

# rehab::rehab carries its include folder, C++20 and its dependencies.
find_package(rehab 0.1 CONFIG REQUIRED)

add_executable(custom_controller main.cpp)
target_link_libraries(custom_controller PRIVATE rehab::rehab)
target_compile_options(custom_controller PRIVATE -Wall -Wextra)
