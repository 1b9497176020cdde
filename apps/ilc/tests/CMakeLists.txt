# Tests of the ilc tool: unit tests of the CSV code, and end-to-end tests that run the `ilc`
# executable as a user would (learning against a simulated plant, SIGKILL during updates,
# every bad input, the output and locking rules). The crash tests run the test build with the
# ILC_FAULT points (ILC_FAULT_EXE); everything else runs the Release tool (ILC_EXE).
add_executable(ilc_app_tests tool.cpp test_csv.cpp test_job.cpp test_learning.cpp test_crash.cpp
                             test_bad_input.cpp test_safety.cpp test_store.cpp test_workflow.cpp
                             test_prune.cpp test_signal_files.cpp
                             test_families_tool.cpp test_model_free_tool.cpp
                             test_constraints_tool.cpp
                             test_groups_tool.cpp
                             test_groups_workflow.cpp)
target_include_directories(ilc_app_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ilc_app_tests PRIVATE ilc_app PkgConfig::XXHASH GTest::gtest GTest::gtest_main ilc_warnings)
target_compile_definitions(ilc_app_tests PRIVATE ILC_EXE="$<TARGET_FILE:ilc_cli>"
                           ILC_FAULT_EXE="$<TARGET_FILE:ilc_cli_faults>"
                           ILC_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
add_dependencies(ilc_app_tests ilc_cli ilc_cli_faults)
include(GoogleTest)
gtest_discover_tests(ilc_app_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS app TIMEOUT 120)

# The core tool links no MuJoCo (it runs next to a machine controller).
add_test(NAME ilc_links_no_mujoco
         COMMAND ${CMAKE_COMMAND} -D EXE=$<TARGET_FILE:ilc_cli> -P ${CMAKE_CURRENT_SOURCE_DIR}/no_mujoco.cmake)
set_tests_properties(ilc_links_no_mujoco PROPERTIES LABELS app)

# The installed tool's `ilc plot` runs the installed plotting script (issue 10).
add_test(NAME ilc_installed_plot
         COMMAND ${CMAKE_COMMAND} -D SOURCE_DIR=${PROJECT_SOURCE_DIR} -D BUILD_DIR=${PROJECT_BINARY_DIR}
                 -D WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/installed-plot-test
                 -D BINDIR=${CMAKE_INSTALL_BINDIR} -D DATADIR=${CMAKE_INSTALL_DATADIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/installed_plot.cmake)
set_tests_properties(ilc_installed_plot PROPERTIES LABELS app TIMEOUT 120)
