# The Python module `wirefit` (docs/SIMULATOR.md, "Python"): python/wirefit/__init__.py
# and its native part `_core` (pybind11), built into build/…/python/wirefit
# and installed to WIREFIT_PYTHON_DIR under the prefix.
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG)
if(NOT pybind11_FOUND)
  message(STATUS "pybind11 not found (Debian: pybind11-dev python3-dev): no Python module")
  return()
endif()
pybind11_add_module(wirefit_python MODULE NO_EXTRAS core.cpp)
set_target_properties(wirefit_python PROPERTIES OUTPUT_NAME _core
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/wirefit)
target_link_libraries(wirefit_python PRIVATE wirefit::proto wirefit::common)
configure_file(wirefit/__init__.py ${CMAKE_BINARY_DIR}/python/wirefit/__init__.py COPYONLY)
set(WIREFIT_PYTHON_DIR lib/python3/dist-packages CACHE STRING
    "where `cmake --install` puts the Python package, relative to the prefix (Debian's layout)")
install(TARGETS wirefit_python LIBRARY DESTINATION ${WIREFIT_PYTHON_DIR}/wirefit)
install(FILES wirefit/__init__.py DESTINATION ${WIREFIT_PYTHON_DIR}/wirefit)

if(WIREFIT_BUILD_TESTS)
  add_test(NAME python.module
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python.module PROPERTIES TIMEOUT 300 LABELS programs ENVIRONMENT
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python;WIREFIT_SIM=$<TARGET_FILE:wirefit-sim>;WIREFIT_INSPECT=$<TARGET_FILE:wirefit-inspect>")
endif()
