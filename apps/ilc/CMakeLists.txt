# The ilc command-line tool: job file, signal files, the SQLite store and the commands.
find_package(CLI11 CONFIG REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(SQLite3 REQUIRED)

add_library(ilc_app STATIC
  src/commands.cpp src/csv.cpp src/files.cpp src/job.cpp src/numbers.cpp src/sqlite.cpp src/store.cpp src/workflow.cpp)
target_include_directories(ilc_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(ilc_app PUBLIC ilc::ilc yaml-cpp SQLite::SQLite3 Threads::Threads PRIVATE ilc_warnings)
target_compile_definitions(ilc_app PUBLIC ILC_APP_VERSION="${PROJECT_VERSION}")
target_link_libraries(ilc_app PUBLIC CLI11::CLI11)
# `ilc plot` and `ilc check --plot` run scripts/plot_learning.py with the first python3 on PATH
# that imports matplotlib and numpy (ILC_PYTHON overrides it at run time).
if(NOT ILC_PLOT_PYTHON)
  string(REPLACE ":" ";" _ilc_path_dirs "$ENV{PATH}")
  foreach(_dir IN LISTS _ilc_path_dirs)
    if(NOT ILC_PLOT_PYTHON AND EXISTS "${_dir}/python3")
      execute_process(COMMAND "${_dir}/python3" -c "import matplotlib, numpy" RESULT_VARIABLE _rc OUTPUT_QUIET ERROR_QUIET)
      if(_rc EQUAL 0)
        set(ILC_PLOT_PYTHON "${_dir}/python3" CACHE FILEPATH "python3 with matplotlib and numpy for ilc plot")
      endif()
    endif()
  endforeach()
endif()
set_source_files_properties(src/workflow.cpp PROPERTIES COMPILE_DEFINITIONS
  "ILC_PLOT_PYTHON=\"${ILC_PLOT_PYTHON}\";ILC_PLOT_SCRIPT=\"${PROJECT_SOURCE_DIR}/scripts/plot_learning.py\"")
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
