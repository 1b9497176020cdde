# Every bench/bench_*.cpp is one Google Benchmark executable.
file(GLOB ILC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${ILC_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ilc::ilc benchmark::benchmark ilc_warnings)
endforeach()
