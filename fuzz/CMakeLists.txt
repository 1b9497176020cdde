# libFuzzer harnesses for the inputs the tool reads: signal files (CSV, .npy), job files and store
# files. Configured by scripts/test.sh in its own clang build (build-fuzz) with
#   -DCMAKE_CXX_COMPILER=clang++-14 -DILC_BUILD_FUZZ=ON
#   -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined ..."
# so that the library and the app code are instrumented; each harness links libFuzzer's main.
# `ctest -L fuzz` runs each harness for ILC_FUZZ_SECONDS (the environment variable, else this
# cache variable) from the seed corpus in corpus/<harness>/; a crash, a sanitizer report or an
# exception other than InputError/Failure fails the test.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "ILC_BUILD_FUZZ needs clang with libFuzzer (configure with -DCMAKE_CXX_COMPILER=clang++-14)")
endif()
set(ILC_FUZZ_SECONDS 60 CACHE STRING "Seconds each fuzz harness runs under ctest -L fuzz")

foreach(harness csv job store npy)
  add_executable(fuzz_${harness} fuzz_${harness}.cpp)
  target_link_libraries(fuzz_${harness} PRIVATE ilc_app)
  target_link_options(fuzz_${harness} PRIVATE -fsanitize=fuzzer)
  add_test(NAME fuzz_${harness}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-fuzzer.sh $<TARGET_FILE:fuzz_${harness}> ${ILC_FUZZ_SECONDS}
                   ${CMAKE_CURRENT_BINARY_DIR}/work-${harness} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${harness})
  # Generous: the harness stops itself after ILC_FUZZ_SECONDS.
  set_tests_properties(fuzz_${harness} PROPERTIES LABELS fuzz TIMEOUT 3600)
endforeach()
