cmake_minimum_required(VERSION 3.25)
project(ilc VERSION 0.1.0 LANGUAGES CXX)

set(ILC_TOP_LEVEL OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(ILC_TOP_LEVEL ON)
endif()

option(ILC_BUILD_TESTS "Build the test suite" ${ILC_TOP_LEVEL})
option(ILC_BUILD_BENCHMARKS "Build the Google Benchmark targets" ${ILC_TOP_LEVEL})
option(ILC_BUILD_EXAMPLES "Build the examples" ${ILC_TOP_LEVEL})
option(ILC_BUILD_APP "Build the ilc command-line tool" ${ILC_TOP_LEVEL})
option(ILC_BUILD_ROBOT "Build the MuJoCo robot experiment" ${ILC_TOP_LEVEL})
option(ILC_INSTALL "Install the library, its headers and its CMake package (and the tool)" ${ILC_TOP_LEVEL})
option(ILC_WERROR "Treat warnings as errors" OFF)
option(ILC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ILC_BUILD_FUZZ "Build the libFuzzer harnesses in fuzz/ (clang only; see scripts/test.sh)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# Release by default, but only when ilc is the project being built: a parent project's choice
# (or its absence) is left alone.
if(ILC_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Before any install destination is expanded (the export below uses CMAKE_INSTALL_INCLUDEDIR).
include(GNUInstallDirs)
# ilc_find_python(): the one finder of a Python interpreter (bindings, plots, experiment figures).
include(${PROJECT_SOURCE_DIR}/cmake/IlcFindPython.cmake)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

# Warnings and sanitizers for every target of this project (not for consumers).
add_library(ilc_warnings INTERFACE)
target_compile_options(ilc_warnings INTERFACE -Wall -Wextra -Wpedantic $<$<BOOL:${ILC_WERROR}>:-Werror>)
if(ILC_SANITIZE)
  # GCC 12 reports false -Wmaybe-uninitialized inside libstdc++ (std::regex, std::function)
  # when sanitizers are on; the Release build keeps the warning.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
                      -Wno-maybe-uninitialized)
  add_link_options(-fsanitize=address,undefined)
  # Executables not position independent: a sanitized PIE carries 1.3 million relative
  # relocations (35 MB of instrumented globals) that the loader applies at every start, and the
  # tests start the sanitized ilc hundreds of times (10 `ilc --version`, back to back on a busy
  # machine: 3.67 s not PIE, 4.15 s as PIE).
  add_link_options($<$<STREQUAL:$<TARGET_PROPERTY:TYPE>,EXECUTABLE>:-no-pie>)
endif()

file(GLOB ILC_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cpp)
add_library(ilc ${ILC_SOURCES})
add_library(ilc::ilc ALIAS ilc)
target_include_directories(ilc PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The library starts no thread of its own in its headers: Threads is a private dependency (a
# static libilc still carries it to the consumer's link line, hence find_dependency below).
target_link_libraries(ilc PUBLIC Eigen3::Eigen PRIVATE Threads::Threads $<BUILD_INTERFACE:ilc_warnings>)
target_compile_features(ilc PUBLIC cxx_std_20)
set_target_properties(ilc PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(ILC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
  if(ILC_INSTALL)
    # The installed package used from the outside: this build installed to a prefix, and a
    # find_package(ilc) consumer built and run against it.
    add_test(NAME ilc_find_package
      COMMAND ${CMAKE_COMMAND} -D BUILD_DIR=${PROJECT_BINARY_DIR}
              -D WORK_DIR=${PROJECT_BINARY_DIR}/find-package-test
              -P ${PROJECT_SOURCE_DIR}/cmake/test/find-package/run.cmake)
    set_tests_properties(ilc_find_package PROPERTIES LABELS install TIMEOUT 300)
  endif()
endif()
if(ILC_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(ILC_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(ILC_BUILD_ROBOT AND EXISTS ${PROJECT_SOURCE_DIR}/robot/CMakeLists.txt)
  add_subdirectory(robot)
endif()
if(ILC_BUILD_APP AND EXISTS ${PROJECT_SOURCE_DIR}/apps/ilc/CMakeLists.txt)
  add_subdirectory(apps/ilc)
endif()
if(ILC_BUILD_FUZZ)
  enable_testing()
  add_subdirectory(fuzz)
endif()
# --- Python bindings (python/, issue 12): `import ilc` with numpy. On by default for the
# top-level project when pybind11 and an interpreter that imports numpy are found; needs the
# tool's library (job file, store), so ILC_BUILD_APP too.
set(ILC_PYTHON_DEFAULT OFF)
if((ILC_TOP_LEVEL OR ILC_BUILD_PYTHON) AND EXISTS ${PROJECT_SOURCE_DIR}/python/FindIlcPython.cmake)
  include(${PROJECT_SOURCE_DIR}/python/FindIlcPython.cmake)
endif()
option(ILC_BUILD_PYTHON "Build the Python package (pybind11, numpy)" ${ILC_PYTHON_DEFAULT})
if(ILC_BUILD_PYTHON)
  add_subdirectory(python)
endif()
# --- end of the Python bindings block

# Install and export so that find_package(ilc) works (tests/find-package checks it from a fresh
# configure).
if(ILC_INSTALL)
  include(CMakePackageConfigHelpers)
  install(TARGETS ilc EXPORT ilcTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/ilc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT ilcTargets NAMESPACE ilc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ilc)
  file(WRITE ${PROJECT_BINARY_DIR}/ilcConfig.cmake.in
    "@PACKAGE_INIT@\ninclude(CMakeFindDependencyMacro)\nfind_dependency(Eigen3 3.4 NO_MODULE)\nfind_dependency(Threads)\ninclude(\"\${CMAKE_CURRENT_LIST_DIR}/ilcTargets.cmake\")\n")
  configure_package_config_file(${PROJECT_BINARY_DIR}/ilcConfig.cmake.in
    ${PROJECT_BINARY_DIR}/ilcConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ilc)
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/ilcConfigVersion.cmake COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/ilcConfig.cmake ${PROJECT_BINARY_DIR}/ilcConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ilc)
endif()
