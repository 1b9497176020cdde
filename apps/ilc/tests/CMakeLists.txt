# Tests of the ilc tool: unit tests of the CSV, job and store code, and end-to-end tests that
# run the `ilc` executable as a user would.
add_executable(ilc_app_tests test_csv.cpp)
target_link_libraries(ilc_app_tests PRIVATE ilc_app GTest::gtest GTest::gtest_main ilc_warnings)
target_compile_definitions(ilc_app_tests PRIVATE ILC_EXE="$<TARGET_FILE:ilc_cli>")
add_dependencies(ilc_app_tests ilc_cli)
include(GoogleTest)
gtest_discover_tests(ilc_app_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS app)
