# Numbered, runnable examples; registered as tests when tests are on.
file(GLOB ILC_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/[0-9]*.cpp)
foreach(src ${ILC_EXAMPLE_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(example_${name} ${src})
  target_link_libraries(example_${name} PRIVATE ilc::ilc ilc_warnings)
endforeach()

if(ILC_BUILD_TESTS)
  add_test(NAME example_01_paper_simulation COMMAND example_01_paper_simulation --quick)
  add_test(NAME example_03_design_workflow COMMAND example_03_design_workflow --quick)
  add_test(NAME example_04_families COMMAND example_04_families --quick)
  add_test(NAME example_05_coupled_axes COMMAND example_05_coupled_axes --quick)
  if(ILC_BUILD_APP)
    # The README's worked example: the tool between trials of example 2's machine.
    add_test(NAME example_02_readme_worked_example
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tool/worked-example.sh
                     $<TARGET_FILE:ilc_cli> $<TARGET_FILE:example_02_simulated_machine>)
  endif()
endif()

# docs/figures/families.png, the figure of example 4 (docs/algorithms.md):
#   cmake --build build --target families_figure
# runs example_04_families --quick (n = 200, the table of docs/algorithms.md) and scripts/plot_families.py with the interpreter that
# imports matplotlib and numpy (cmake/IlcFindPython.cmake). Not part of `all`.
ilc_find_python(ILC_PLOT_PYTHON IMPORTS matplotlib numpy
                DOC "Python interpreter for the figures (matplotlib, numpy); empty: none found")
if(ILC_PLOT_PYTHON)
  add_custom_target(families_figure
    COMMAND example_04_families --quick --csv ${CMAKE_CURRENT_BINARY_DIR}/families.csv
    COMMAND ${ILC_PLOT_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/plot_families.py
            ${CMAKE_CURRENT_BINARY_DIR}/families.csv ${PROJECT_SOURCE_DIR}/docs/figures/families.png
    DEPENDS example_04_families
    COMMENT "docs/figures/families.png from example_04_families"
    VERBATIM)
endif()
