# The ilc command-line tool: job file, signal files, the SQLite store and the commands. It runs
# next to a machine controller and links no MuJoCo: `ilc experiment` runs the separate
# `ilc-experiment` executable of robot/ (commands.cpp, exec_experiment).
find_package(CLI11 CONFIG REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(SQLite3 REQUIRED)
# xxHash (XXH3-64) for the store's checksums: Debian's libxxhash-dev, found through pkg-config.
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
# libmatio (Debian's libmatio-dev, with HDF5 for v7.3) for .mat signal files.
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
# The ilc executable links libmatio and HDF5 from their static archives, which Debian ships in
# the same packages: the shared libhdf5 brings libcurl, GnuTLS, Kerberos and LDAP, 31 more
# libraries whose loading cost every ilc command ~15 ms on the development machine (a program
# that only links libmatio: 15 ms of CPU and 588 page faults, against 1.5 ms and 49), where the
# archives need only zlib and libaec. The archives are not position independent, so whatever
# is a shared object (the Python module) or needs matio itself (the tests) links the shared
# libraries; a target chooses the archives with the property ILC_STATIC_MATIO.
option(ILC_STATIC_MATIO "Link the ilc executable with libmatio.a and libhdf5.a when they exist" ON)
find_library(ILC_MATIO_ARCHIVE NAMES libmatio.a HINTS ${MATIO_LIBRARY_DIRS})
find_library(ILC_HDF5_ARCHIVE NAMES libhdf5.a libhdf5_serial.a HINTS ${MATIO_LIBRARY_DIRS})
find_library(ILC_SZ_LIBRARY NAMES sz)
find_package(ZLIB)
add_library(ilc_matio_archives INTERFACE)
if(ILC_STATIC_MATIO AND ILC_MATIO_ARCHIVE AND ILC_HDF5_ARCHIVE AND ILC_SZ_LIBRARY AND ZLIB_FOUND)
  target_link_libraries(ilc_matio_archives INTERFACE ${ILC_MATIO_ARCHIVE} ${ILC_HDF5_ARCHIVE} ZLIB::ZLIB
                        ${ILC_SZ_LIBRARY} m ${CMAKE_DL_LIBS} Threads::Threads)
  message(STATUS "ilc: the executable links ${ILC_MATIO_ARCHIVE} and ${ILC_HDF5_ARCHIVE}")
else()
  target_link_libraries(ilc_matio_archives INTERFACE PkgConfig::MATIO)
  message(STATUS "ilc: the executable links the shared libmatio (no static archives found)")
endif()
set(ILC_MATIO_LINK "$<IF:$<BOOL:$<TARGET_PROPERTY:ILC_STATIC_MATIO>>,ilc_matio_archives,PkgConfig::MATIO>")

# The sources without crash points, compiled once for both builds of the tool.
add_library(ilc_app_objects OBJECT src/csv.cpp src/job.cpp src/matfile.cpp src/npy.cpp src/numbers.cpp
            src/sqlite.cpp src/store.cpp src/workflow.cpp)
target_include_directories(ilc_app_objects PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(ilc_app_objects PUBLIC ilc::ilc yaml-cpp SQLite::SQLite3 Threads::Threads PkgConfig::XXHASH ${ILC_MATIO_LINK} CLI11::CLI11 PRIVATE ilc_warnings)
target_include_directories(ilc_app_objects PRIVATE $<TARGET_PROPERTY:PkgConfig::MATIO,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_definitions(ilc_app_objects PUBLIC ILC_APP_VERSION="${PROJECT_VERSION}")

# Where `ilc experiment` looks in the build tree (only when the running ilc is the one built
# here, i.e. its directory is this one).
set(ILC_APP_SOURCES src/commands.cpp src/files.cpp)
set(ILC_APP_DEFINITIONS ILC_TOOL_BUILD_DIR="${CMAKE_CURRENT_BINARY_DIR}"
                        ILC_EXPERIMENT_BUILD_DIR="${PROJECT_BINARY_DIR}/robot")

add_library(ilc_app STATIC ${ILC_APP_SOURCES} $<TARGET_OBJECTS:ilc_app_objects>)
target_link_libraries(ilc_app PUBLIC ilc_app_objects PRIVATE ilc_warnings)
target_compile_definitions(ilc_app PRIVATE ${ILC_APP_DEFINITIONS})
# `ilc plot` and `ilc check --plot` run scripts/plot_learning.py with the interpreter found
# here (cmake/IlcFindPython.cmake; ILC_PYTHON overrides it at run time). The installed ilc runs
# the installed copy of the script (share/ilc/plot_learning.py), found relative to the
# executable (workflow.cpp, plot_script); the ilc of the build tree runs the source tree's.
ilc_find_python(ILC_PLOT_PYTHON IMPORTS matplotlib numpy
                DOC "python3 with matplotlib and numpy for ilc plot (empty: none)")
set_source_files_properties(src/workflow.cpp PROPERTIES COMPILE_DEFINITIONS
  "ILC_PLOT_PYTHON=\"${ILC_PLOT_PYTHON}\";ILC_PLOT_SCRIPT=\"${PROJECT_SOURCE_DIR}/scripts/plot_learning.py\";ILC_PLOT_SCRIPT_INSTALLED=\"${CMAKE_INSTALL_DATADIR}/ilc/plot_learning.py\"")

add_executable(ilc_cli main.cpp)
set_target_properties(ilc_cli PROPERTIES OUTPUT_NAME ilc)
target_link_libraries(ilc_cli PRIVATE ilc_app CLI11::CLI11 ilc_warnings)
set_target_properties(ilc_cli PROPERTIES ILC_STATIC_MATIO ON)
if(ILC_INSTALL)
  # The tool and the script its `plot` runs (component `tool`: cmake --install B --component tool).
  install(TARGETS ilc_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tool)
  install(FILES ${PROJECT_SOURCE_DIR}/scripts/plot_learning.py DESTINATION ${CMAKE_INSTALL_DATADIR}/ilc
          COMPONENT tool)
endif()

if(ILC_BUILD_TESTS)
  # A test build of the tool with the ILC_FAULT crash points (files.hpp) compiled in; the
  # Release `ilc` above has none.
  add_library(ilc_app_faults STATIC ${ILC_APP_SOURCES} $<TARGET_OBJECTS:ilc_app_objects>)
  target_link_libraries(ilc_app_faults PUBLIC ilc_app_objects PRIVATE ilc_warnings)
  target_compile_definitions(ilc_app_faults PUBLIC ILC_FAULT_INJECTION PRIVATE ${ILC_APP_DEFINITIONS})
  add_executable(ilc_cli_faults main.cpp)
  set_target_properties(ilc_cli_faults PROPERTIES OUTPUT_NAME ilc-with-faults RUNTIME_OUTPUT_DIRECTORY
                        ${CMAKE_CURRENT_BINARY_DIR}/faults)
  target_link_libraries(ilc_cli_faults PRIVATE ilc_app_faults CLI11::CLI11 ilc_warnings)
  set_target_properties(ilc_cli_faults PROPERTIES ILC_STATIC_MATIO ON)
  add_subdirectory(tests)
endif()
