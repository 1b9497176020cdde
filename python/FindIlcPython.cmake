# Finds the Python interpreter for the bindings: the first candidate that imports numpy and has
# the development headers, then pybind11 for it. Sets ILC_PYTHON_DEFAULT (ON when both are found
# and this is the top-level project with the tool) and, when found, Python3_EXECUTABLE.
#
# Candidates, in this order: Python3_EXECUTABLE if the user gave one; then python3, python3.11 and
# python as found on PATH; then the same names in /usr/bin and /usr/local/bin. On some machines a
# python3 without numpy (pyenv, a virtualenv) comes first on PATH: it is tested and passed over.
set(ILC_PYTHON_DEFAULT OFF)
set(ILC_PYTHON_WANTED OFF)
if(DEFINED ILC_BUILD_PYTHON)
  set(ILC_PYTHON_WANTED ${ILC_BUILD_PYTHON})
elseif(ILC_TOP_LEVEL AND ILC_BUILD_APP)
  set(ILC_PYTHON_WANTED ON)
endif()

if(ILC_PYTHON_WANTED)
  set(_ilc_candidates)
  if(Python3_EXECUTABLE)
    list(APPEND _ilc_candidates ${Python3_EXECUTABLE})
  else()
    foreach(_name python3 python3.11 python)
      find_program(_ilc_py NAMES ${_name} NO_CACHE)
      if(_ilc_py)
        list(APPEND _ilc_candidates ${_ilc_py})
      endif()
      unset(_ilc_py)
    endforeach()
    foreach(_dir /usr/bin /usr/local/bin)
      foreach(_name python3 python3.11)
        if(EXISTS ${_dir}/${_name})
          list(APPEND _ilc_candidates ${_dir}/${_name})
        endif()
      endforeach()
    endforeach()
  endif()
  list(REMOVE_DUPLICATES _ilc_candidates)

  set(_ilc_python "")
  foreach(_cand ${_ilc_candidates})
    execute_process(
      COMMAND ${_cand} -c
              "import numpy, sysconfig, os; assert os.path.exists(os.path.join(sysconfig.get_paths()['include'], 'Python.h')); print(numpy.__version__)"
      RESULT_VARIABLE _rc OUTPUT_VARIABLE _numpy_version ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
    if(_rc EQUAL 0)
      set(_ilc_python ${_cand})
      break()
    endif()
    message(STATUS "ilc python: ${_cand} has no numpy or no Python.h, passed over")
  endforeach()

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
    message(STATUS "ilc python: no interpreter with numpy and Python.h among: ${_ilc_candidates}; the bindings are off")
  endif()
endif()
