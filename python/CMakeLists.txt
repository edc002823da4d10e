# The Python package `rehab` (docs/LIBRARY.md): a pybind11 module over rehab::cli::run, and the
# Python layer in python/rehab/. The build assembles an installable tree in build/python with the
# install layout inside the package (rehab/lib/_rehab*.so, rehab/bin/rehab,
# rehab/share/rehab/devices), so the module finds its devices and the binary of a sweep's children
# as the installed binary does (core/resources.hpp). Debian's Python (/usr/bin/python3) is the
# one with numpy and pytest; another interpreter first on PATH (pyenv) would not see them.
set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python of the bindings and their tests")
find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 REQUIRED CONFIG)

set(REHAB_PY_TREE ${CMAKE_BINARY_DIR}/python)
set(REHAB_PY_PKG ${REHAB_PY_TREE}/rehab)
pybind11_add_module(_rehab MODULE NO_EXTRAS ${CMAKE_CURRENT_SOURCE_DIR}/src/module.cpp)
target_link_libraries(_rehab PRIVATE rehab_cli)
target_compile_options(_rehab PRIVATE ${REHAB_WARNINGS} ${REHAB_PREFIX_MAP})
set_target_properties(_rehab PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${REHAB_PY_PKG}/lib)

file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/VERSION "${PROJECT_VERSION}\n")
file(GLOB REHAB_PY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/rehab/*.py)
file(GLOB_RECURSE REHAB_DEVICE_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/devices/*)
set(REHAB_PY_STAMP ${REHAB_PY_TREE}/.copied)
add_custom_command(OUTPUT ${REHAB_PY_STAMP}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${REHAB_PY_PKG}/bin ${REHAB_PY_PKG}/share/rehab
  COMMAND ${CMAKE_COMMAND} -E copy ${REHAB_PY_FILES} ${CMAKE_CURRENT_BINARY_DIR}/VERSION
    ${REHAB_PY_PKG}/
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/rehab/lib/__init__.py
    ${REHAB_PY_PKG}/lib/
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml
    ${CMAKE_CURRENT_SOURCE_DIR}/setup.py ${REHAB_PY_TREE}/
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${REHAB_PY_PKG}/share/rehab/devices
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_SOURCE_DIR}/devices
    ${REHAB_PY_PKG}/share/rehab/devices
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:rehab> ${REHAB_PY_PKG}/bin/rehab
  COMMAND ${CMAKE_COMMAND} -E touch ${REHAB_PY_STAMP}
  DEPENDS ${REHAB_PY_FILES} ${CMAKE_CURRENT_BINARY_DIR}/VERSION
    ${CMAKE_CURRENT_SOURCE_DIR}/rehab/lib/__init__.py
    ${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml
    ${CMAKE_CURRENT_SOURCE_DIR}/setup.py ${REHAB_DEVICE_FILES} rehab
  COMMENT "Assembling the Python package in ${REHAB_PY_TREE}")
add_custom_target(rehab_python_tree ALL DEPENDS ${REHAB_PY_STAMP})
add_dependencies(rehab_python_tree _rehab)

# pytest against the build tree (PYTHONPATH), with Debian's Python.
add_test(NAME python.pytest
  COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${REHAB_PY_TREE} PYTHONDONTWRITEBYTECODE=1
    REHAB_PY_TREE=${REHAB_PY_TREE} REHAB_CLI=$<TARGET_FILE:rehab>
    ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
set_tests_properties(python.pytest PROPERTIES TIMEOUT 400)
