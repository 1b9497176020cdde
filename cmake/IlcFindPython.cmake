# ilc_find_python(<var> IMPORTS <module>... [HEADERS] [DOC <text>])
#
# The one finder of a Python interpreter for ilc: the bindings (python/), the figures of
# `ilc plot` / `ilc check --plot` (apps/ilc) and those of the robot experiment (robot/) all use it.
#
# Sets the cache variable <var> to the first candidate interpreter that imports every <module>
# (and, with HEADERS, has the development headers, Python.h), or to "" when none does. A value
# the user gives (-D<var>=...) is kept and not probed again.
#
# Candidates, in this order: Python3_EXECUTABLE when the user gave one; then every python3,
# python3.N and python in every directory of PATH, in PATH order, followed by CMake's own system
# program directories (CMAKE_SYSTEM_PROGRAM_PATH). find_package(Python3) and find_program stop
# at the first python3 on PATH; on some machines that one (pyenv, a virtualenv) has no numpy, so
# every candidate is tried and those that fail are passed over. No path is written in here.
include_guard(GLOBAL)

function(ilc_find_python var)
  cmake_parse_arguments(PARSE_ARGV 1 arg "HEADERS" "DOC" "IMPORTS")
  if(DEFINED CACHE{${var}})
    return()
  endif()
  if(NOT arg_DOC)
    set(arg_DOC "Python interpreter that imports ${arg_IMPORTS} (empty: none found)")
  endif()

  set(dirs "")
  if(DEFINED ENV{PATH})
    string(REPLACE ":" ";" dirs "$ENV{PATH}")
  endif()
  list(APPEND dirs ${CMAKE_SYSTEM_PROGRAM_PATH})
  set(candidates "")
  if(Python3_EXECUTABLE)
    list(APPEND candidates "${Python3_EXECUTABLE}")
  endif()
  foreach(dir IN LISTS dirs)
    if(dir STREQUAL "")
      continue()
    endif()
    foreach(name python3 python3.13 python3.12 python3.11 python3.10 python3.9 python)
      if(EXISTS "${dir}/${name}" AND NOT IS_DIRECTORY "${dir}/${name}")
        list(APPEND candidates "${dir}/${name}")
      endif()
    endforeach()
  endforeach()
  list(REMOVE_DUPLICATES candidates)

  string(REPLACE ";" ", " modules "${arg_IMPORTS}")
  set(probe "import ${modules}")
  if(arg_HEADERS)
    string(APPEND probe "; import sysconfig, os; assert os.path.exists(os.path.join(sysconfig.get_paths()['include'], 'Python.h'))")
  endif()
  set(found "")
  foreach(candidate IN LISTS candidates)
    execute_process(COMMAND "${candidate}" -c "${probe}" RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET
                    TIMEOUT 60)
    if(rc EQUAL 0)
      set(found "${candidate}")
      break()
    endif()
  endforeach()
  set(what "${modules}")
  if(arg_HEADERS)
    string(APPEND what " and has Python.h")
  endif()
  if(found)
    message(STATUS "ilc: ${var} = ${found} (imports ${what})")
  else()
    message(STATUS "ilc: ${var}: no interpreter imports ${what} among: ${candidates}")
  endif()
  set(${var} "${found}" CACHE FILEPATH "${arg_DOC}")
endfunction()
