# Tests of the ilc tool: unit tests of the CSV code, and end-to-end tests that run the `ilc`
# executable as a user would (learning against a simulated plant, SIGKILL during updates,
# every bad input).
add_executable(ilc_app_tests tool.cpp test_csv.cpp test_job.cpp test_learning.cpp test_crash.cpp test_bad_input.cpp test_workflow.cpp)
target_include_directories(ilc_app_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ilc_app_tests PRIVATE ilc_app GTest::gtest GTest::gtest_main ilc_warnings)
target_compile_definitions(ilc_app_tests PRIVATE ILC_EXE="$<TARGET_FILE:ilc_cli>")
add_dependencies(ilc_app_tests ilc_cli)
include(GoogleTest)
gtest_discover_tests(ilc_app_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS app TIMEOUT 120)
if(TARGET ilc_robot)
  # The experiment subcommand is wired to the robot library: a bad option is exit status 2.
  add_test(NAME ilc_experiment_bad_option COMMAND ilc_cli experiment --iterations 0 --out ${CMAKE_CURRENT_BINARY_DIR}/exp-bad)
  set_tests_properties(ilc_experiment_bad_option PROPERTIES LABELS app WILL_FAIL FALSE
    PASS_REGULAR_EXPRESSION "ilc: error: experiment: .*iterations")
endif()
