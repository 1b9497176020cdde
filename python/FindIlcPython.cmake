# Finds the Python interpreter for the bindings with the project's one finder, ilc_find_python
# (cmake/IlcFindPython.cmake): the first candidate that imports numpy and has the development
# headers; then pybind11 for it. Sets ILC_PYTHON_DEFAULT (ON when both are found
# and this is the top-level project with the tool) and, when found, Python3_EXECUTABLE.
# On some machines a python3 without numpy (pyenv, a virtualenv) comes first on PATH: it is
# tested and passed over.
set(ILC_PYTHON_DEFAULT OFF)
set(ILC_PYTHON_WANTED OFF)
if(DEFINED ILC_BUILD_PYTHON)
  set(ILC_PYTHON_WANTED ${ILC_BUILD_PYTHON})
elseif(ILC_TOP_LEVEL AND ILC_BUILD_APP)
  set(ILC_PYTHON_WANTED ON)
endif()

if(ILC_PYTHON_WANTED)
  # The interpreter: the first that imports numpy and has Python.h (cmake/IlcFindPython.cmake).
  ilc_find_python(ILC_BINDINGS_PYTHON IMPORTS numpy HEADERS
                  DOC "Python interpreter of the bindings (imports numpy, has Python.h; empty: none)")
  set(_ilc_python "${ILC_BINDINGS_PYTHON}")
  if(_ilc_python)
    execute_process(COMMAND ${_ilc_python} -c "import numpy; print(numpy.__version__)"
                    OUTPUT_VARIABLE _numpy_version ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
  endif()

  if(_ilc_python)
    set(Python3_EXECUTABLE ${_ilc_python} CACHE FILEPATH "The Python interpreter of the bindings" FORCE)
    find_package(Python3 COMPONENTS Interpreter Development.Module)
    if(Python3_FOUND)
      find_package(pybind11 CONFIG QUIET)
    endif()
    if(Python3_FOUND AND pybind11_FOUND)
      message(STATUS "ilc python: ${Python3_EXECUTABLE} (Python ${Python3_VERSION}, numpy ${_numpy_version}, pybind11 ${pybind11_VERSION})")
      set(ILC_PYTHON_DEFAULT ON)
    else()
      message(STATUS "ilc python: pybind11 not found (Debian: pybind11-dev); the bindings are off")
    endif()
  else()
    message(STATUS "ilc python: no interpreter with numpy and Python.h; the bindings are off")
  endif()
endif()
