# The Python module (docs/python.md): formation._formation (pybind11) inside the package
# python/formation. The build tree's ${CMAKE_CURRENT_BINARY_DIR} is a PYTHONPATH entry that holds
# the package; `cmake --install` puts it into ${FORMATION_PYTHON_INSTALL_DIR}.
# FORMATION_BUILD_PYTHON = AUTO | ON | OFF: AUTO builds it when pybind11 is found.
formation_tristate(FORMATION_BUILD_PYTHON python_mode)
if(python_mode STREQUAL "OFF")
  return()
endif()
# The Debian packages (python3-numpy, python3-pybind11, python3-pytest) belong to the system
# interpreter, which a python3 earlier on PATH (pyenv, a venv) may lack: prefer /usr/bin/python3
# unless -DPython_EXECUTABLE=... names another.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3 QUIET COMPONENTS Interpreter Development.Module)
if(Python_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  if(python_mode STREQUAL "ON")
    message(FATAL_ERROR "FORMATION_BUILD_PYTHON=ON but Python 3 (interpreter and headers) or pybind11 was "
                        "not found (apt-get install pybind11-dev python3-pybind11 python3-dev)")
  endif()
  message(STATUS "formation: Python 3 or pybind11 not found, the Python module is not built")
  return()
endif()

set(FORMATION_PYTHON_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/python3/dist-packages" CACHE STRING
    "Where cmake --install puts the Python package formation (relative to the prefix)")
set(package_dir ${CMAKE_CURRENT_BINARY_DIR}/formation)

# NO_EXTRAS: no LTO and no stripping, so the module runs the very objects the C++ programs link.
pybind11_add_module(formation_python MODULE NO_EXTRAS src/formation_module.cpp)
formation_defaults(formation_python)
target_link_libraries(formation_python PRIVATE formation::envs formation::core)
set_target_properties(formation_python PROPERTIES OUTPUT_NAME _formation
                                                  LIBRARY_OUTPUT_DIRECTORY ${package_dir})
# The pure-Python part of the package next to the module in the build tree (an edit re-runs the
# configure step, which copies it again).
configure_file(formation/__init__.py ${package_dir}/__init__.py COPYONLY)

install(TARGETS formation_python LIBRARY DESTINATION ${FORMATION_PYTHON_INSTALL_DIR}/formation)
install(FILES formation/__init__.py DESTINATION ${FORMATION_PYTHON_INSTALL_DIR}/formation)

if(FORMATION_BUILD_TESTS)
  # The same bits as C++: a helper steps FormationBatch and dumps the observations.
  add_executable(formation_python_bits_helper tests/bits_helper.cpp)
  formation_defaults(formation_python_bits_helper)
  target_link_libraries(formation_python_bits_helper PRIVATE formation::envs formation::core)
  add_test(NAME python_env
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_env PROPERTIES LABELS python TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1;OMP_WAIT_POLICY=passive;FORMATION_BITS_HELPER=$<TARGET_FILE:formation_python_bits_helper>")
  # Under AddressSanitizer (the asan preset) the module needs the sanitizer runtime loaded before
  # the interpreter, which is built without it, and libstdc++ loaded with it, so that ASan finds
  # the real __cxa_throw for the module's exceptions. The interpreter keeps its objects until it
  # exits: leak reports would be the interpreter's, so they are off.
  if(CMAKE_CXX_FLAGS MATCHES "-fsanitize=[^ ]*address")
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so
                    OUTPUT_VARIABLE asan_runtime OUTPUT_STRIP_TRAILING_WHITESPACE)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so
                    OUTPUT_VARIABLE cxx_runtime OUTPUT_STRIP_TRAILING_WHITESPACE)
    if(IS_ABSOLUTE "${asan_runtime}" AND IS_ABSOLUTE "${cxx_runtime}")
      set_property(TEST python_env APPEND PROPERTY ENVIRONMENT
                   "LD_PRELOAD=${asan_runtime}:${cxx_runtime}" "ASAN_OPTIONS=detect_leaks=0")
    else()
      message(STATUS "python_env: ${CMAKE_CXX_COMPILER} names no libasan.so/libstdc++.so to "
                     "preload; the test cannot import the sanitized module")
    endif()
  endif()
endif()
