# ctest driver: `cmake --install` of the tool (component `tool`) to a throw-away prefix, then the
# installed ilc records two trials of a small job and draws them with `ilc plot`. The installed
# copy of plot_learning.py is marked first, so the test fails unless that copy (not the source
# tree's) is the one the installed ilc runs.
# -D SOURCE_DIR=... -D BUILD_DIR=... -D WORK_DIR=... -D BINDIR=... -D DATADIR=...
# (CMAKE_INSTALL_BINDIR, _DATADIR)
foreach(v SOURCE_DIR BUILD_DIR WORK_DIR BINDIR DATADIR)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "installed_plot.cmake: -D ${v}=... is required")
  endif()
endforeach()
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})

function(step what)
  execute_process(COMMAND ${ARGN} WORKING_DIRECTORY ${WORK_DIR} RESULT_VARIABLE rc
                  OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "installed-plot test: ${what} failed (${rc}):\n${out}")
  endif()
  message(STATUS "${what}: ok")
endfunction()

step("install the tool" ${CMAKE_COMMAND} --install ${BUILD_DIR} --component tool --prefix ${WORK_DIR}/prefix)
set(ilc ${WORK_DIR}/prefix/${BINDIR}/ilc)
set(script ${WORK_DIR}/prefix/${DATADIR}/ilc/plot_learning.py)
if(NOT EXISTS ${script})
  message(FATAL_ERROR "installed-plot test: cmake --install did not install ${script}")
endif()
file(READ ${script} text)
file(WRITE ${script} "import pathlib, sys; pathlib.Path(sys.argv[3], 'installed-copy-ran').touch()\n${text}")

# The README's worked example job (examples/tool): 500 samples, an adaptive and a traditional axis.
file(COPY ${SOURCE_DIR}/examples/tool/job.yaml ${SOURCE_DIR}/examples/tool/ref.csv DESTINATION ${WORK_DIR})
foreach(k 0 1)
  set(rows "joint1,joint2\n")
  foreach(t RANGE 499)
    math(EXPR v "(${t} * 7 + ${k} * 3) % 11")
    string(APPEND rows "0.0${v},-0.0${v}\n")
  endforeach()
  file(WRITE ${WORK_DIR}/y${k}.csv "${rows}")
endforeach()
step("ilc init" ${ilc} init job.yaml --store s.db --out u0.csv)
step("ilc update 0" ${ilc} update --store s.db --measured y0.csv --out u1.csv)
step("ilc update 1" ${ilc} update --store s.db --measured y1.csv --out u2.csv)
step("ilc plot" ${ilc} plot --store s.db --out fig)
foreach(f installed-copy-ran joint1-norms.png joint1-kappa.png joint1-error.png joint1-spectrum.png)
  if(NOT EXISTS ${WORK_DIR}/fig/${f})
    message(FATAL_ERROR "installed-plot test: the installed ilc plot wrote no fig/${f}")
  endif()
endforeach()
file(REMOVE_RECURSE ${WORK_DIR})
