# ctest driver: configure a throw-away copy of the project (library only) from scratch, install
# it to a prefix, then configure, build and run the consumer against the installed package.
# -D SOURCE_DIR=... -D WORK_DIR=... [-D GENERATOR=...]
foreach(v SOURCE_DIR WORK_DIR)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "run.cmake: -D ${v}=... is required")
  endif()
endforeach()
file(REMOVE_RECURSE ${WORK_DIR})
set(copy ${WORK_DIR}/src)
file(MAKE_DIRECTORY ${copy})
file(COPY ${SOURCE_DIR}/CMakeLists.txt ${SOURCE_DIR}/include ${SOURCE_DIR}/src DESTINATION ${copy})
if(EXISTS ${SOURCE_DIR}/cmake)
  file(COPY ${SOURCE_DIR}/cmake DESTINATION ${copy})
endif()

function(step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "find-package test: ${what} failed (${rc}):\n${out}")
  endif()
  message(STATUS "${what}: ok")
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

# Debug at -O0 without -g: the packaging is what is tested, and Eigen-heavy code compiles
# several times faster unoptimised.
step("configure the library"
  ${CMAKE_COMMAND} -S ${copy} -B ${WORK_DIR}/build -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG=-O0
  -DCMAKE_INSTALL_PREFIX=${WORK_DIR}/prefix -DILC_BUILD_TESTS=OFF -DILC_BUILD_BENCHMARKS=OFF
  -DILC_BUILD_EXAMPLES=OFF -DILC_BUILD_APP=OFF -DILC_BUILD_ROBOT=OFF)
step("build the library" ${CMAKE_COMMAND} --build ${WORK_DIR}/build -j2)
step("install" ${CMAKE_COMMAND} --install ${WORK_DIR}/build)
step("configure the consumer"
  ${CMAKE_COMMAND} -S ${CMAKE_CURRENT_LIST_DIR} -B ${WORK_DIR}/consumer -DCMAKE_BUILD_TYPE=Debug
  -DCMAKE_CXX_FLAGS_DEBUG=-O0
  -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix)
step("build the consumer" ${CMAKE_COMMAND} --build ${WORK_DIR}/consumer)
step("run the consumer" ${WORK_DIR}/consumer/consumer)
message(STATUS "${step_output}")
file(REMOVE_RECURSE ${WORK_DIR})
