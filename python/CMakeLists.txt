# The Python package `ilc`: the extension module ilc._ilc (pybind11) and the pure-Python part,
# laid out in ${CMAKE_CURRENT_BINARY_DIR} so that PYTHONPATH=build/python imports it.
# FindIlcPython.cmake (included from the top level) chose the interpreter.
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(FATAL_ERROR "ILC_BUILD_PYTHON needs pybind11 (Debian: pybind11-dev) and a Python 3 that imports numpy "
                      "(Debian: python3-numpy, python3-dev); set Python3_EXECUTABLE to choose one")
endif()
if(NOT TARGET ilc_app)
  message(FATAL_ERROR "ILC_BUILD_PYTHON needs the tool's library (ILC_BUILD_APP=ON) for ilc.Job and ilc.Store")
endif()

# The module is a shared object: the static libraries it links must be position independent.
# (Set here rather than in their own CMake files; ilc has it already.)
set_target_properties(ilc ilc_app PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(TARGET ilc_app_objects)  # the sources of ilc_app, compiled once as an object library
  set_target_properties(ilc_app_objects PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()
if(TARGET ilc_robot)
  set_target_properties(ilc_robot PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()

set(ILC_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/ilc)
# pybind11_add_module links with -flto unless the project chose: the module's link-time
# optimisation was a serial link of 40-75 s in every build for a module whose work is done in
# the (already optimised) libraries it links. CMAKE_INTERPROCEDURAL_OPTIMIZATION=ON still asks
# for it.
if(NOT DEFINED CMAKE_INTERPROCEDURAL_OPTIMIZATION)
  set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)
endif()
pybind11_add_module(ilc_python MODULE src/module.cpp src/state.cpp src/app.cpp src/safety.cpp
                    src/workflow.cpp src/families.cpp src/mimo.cpp)
target_link_libraries(ilc_python PRIVATE ilc_app ilc_warnings)
set_target_properties(ilc_python PROPERTIES OUTPUT_NAME _ilc LIBRARY_OUTPUT_DIRECTORY ${ILC_PYTHON_PACKAGE_DIR})

# The pure-Python files and the type stubs, copied next to the module.
file(GLOB ILC_PYTHON_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ilc/*.py ${CMAKE_CURRENT_SOURCE_DIR}/ilc/*.pyi
     ${CMAKE_CURRENT_SOURCE_DIR}/ilc/py.typed)
foreach(f ${ILC_PYTHON_FILES})
  get_filename_component(name ${f} NAME)
  configure_file(${f} ${ILC_PYTHON_PACKAGE_DIR}/${name} COPYONLY)
endforeach()

# Install where the chosen interpreter finds packages: its platlib (site-/dist-packages) taken
# relative to its installation prefix, below CMAKE_INSTALL_PREFIX (the default /usr/local gives
# /usr/local/lib/python3.X/dist-packages on Debian).
execute_process(
  COMMAND ${Python3_EXECUTABLE} -c
          "import sysconfig, os; print(os.path.relpath(sysconfig.get_path('platlib'), sysconfig.get_path('data')))"
  OUTPUT_VARIABLE _ilc_site OUTPUT_STRIP_TRAILING_WHITESPACE)
set(ILC_PYTHON_INSTALL_DIR ${_ilc_site} CACHE STRING "Where the Python package is installed, relative to CMAKE_INSTALL_PREFIX")
install(TARGETS ilc_python LIBRARY DESTINATION ${ILC_PYTHON_INSTALL_DIR}/ilc)
install(FILES ${ILC_PYTHON_FILES} DESTINATION ${ILC_PYTHON_INSTALL_DIR}/ilc)

if(ILC_BUILD_TESTS)
  # The C++ side of the bit-for-bit tests: the same computations as python/tests, printed exactly.
  add_executable(ilc_python_reference tests/reference.cpp)
  target_link_libraries(ilc_python_reference PRIVATE ilc::ilc ilc_warnings)
  add_test(NAME python_tests
           COMMAND ${Python3_EXECUTABLE} -m pytest ${CMAKE_CURRENT_SOURCE_DIR}/tests -q -p no:cacheprovider
                   --rootdir=${CMAKE_CURRENT_SOURCE_DIR})
  set(_ilc_py_env "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};ILC_CLI=$<TARGET_FILE:ilc_cli>;ILC_PYTHON_REFERENCE=$<TARGET_FILE:ilc_python_reference>;MPLBACKEND=Agg")
  if(ILC_SANITIZE)
    # The interpreter is not instrumented: the sanitizer runtime is preloaded for the module.
    # Leak checking is off (CPython keeps its objects at exit by design).
    # libstdc++ is preloaded with it: the interpreter does not link it, and ASan's __cxa_throw
    # interceptor must find the real one when it starts.
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE _asan
                    OUTPUT_STRIP_TRAILING_WHITESPACE)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so OUTPUT_VARIABLE _stdcxx
                    OUTPUT_STRIP_TRAILING_WHITESPACE)
    list(APPEND _ilc_py_env "LD_PRELOAD=${_asan} ${_stdcxx}" "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1"
         "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
  endif()
  set_tests_properties(python_tests PROPERTIES LABELS python TIMEOUT 300 ENVIRONMENT "${_ilc_py_env}")
  if(NOT ILC_SANITIZE)
    # cmake --install puts the package where the interpreter finds it (tests/install_test.cmake).
    add_test(NAME python_install
             COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DPREFIX=${CMAKE_CURRENT_BINARY_DIR}/install-test
                     -DPYTHON=${Python3_EXECUTABLE} -DDIR=${ILC_PYTHON_INSTALL_DIR}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/install_test.cmake)
    set_tests_properties(python_install PROPERTIES LABELS "python;install" TIMEOUT 120)
  endif()
endif()
