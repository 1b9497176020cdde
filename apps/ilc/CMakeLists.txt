# The ilc command-line tool: job file, signal files, the SQLite store and the commands.
find_package(CLI11 CONFIG REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(SQLite3 REQUIRED)
# xxHash (XXH3-64) for the store's checksums: Debian's libxxhash-dev, found through pkg-config.
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)

add_library(ilc_app STATIC
  src/commands.cpp src/csv.cpp src/files.cpp src/job.cpp src/numbers.cpp src/sqlite.cpp src/store.cpp)
target_include_directories(ilc_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(ilc_app PUBLIC ilc::ilc yaml-cpp SQLite::SQLite3 Threads::Threads PRIVATE PkgConfig::XXHASH ilc_warnings)
target_compile_definitions(ilc_app PUBLIC ILC_APP_VERSION="${PROJECT_VERSION}")
if(TARGET ilc_robot)
  target_link_libraries(ilc_app PUBLIC ilc_robot)
  target_compile_definitions(ilc_app PRIVATE ILC_HAVE_ROBOT)
endif()

add_executable(ilc_cli main.cpp)
set_target_properties(ilc_cli PROPERTIES OUTPUT_NAME ilc)
target_link_libraries(ilc_cli PRIVATE ilc_app CLI11::CLI11 ilc_warnings)
include(GNUInstallDirs)
install(TARGETS ilc_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(ILC_BUILD_TESTS)
  add_subdirectory(tests)
endif()
