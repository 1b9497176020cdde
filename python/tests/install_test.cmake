# ctest python_install: `cmake --install` puts the package where the chosen interpreter finds it.
# Installs the build tree BUILD into the scratch prefix PREFIX, then checks with the interpreter
# PYTHON that
#  - PREFIX/DIR is one of its site directories for that prefix (site.getsitepackages), and the
#    same DIR under /usr/local is on its sys.path (where the default prefix installs);
#  - a fresh interpreter, outside the build tree and without PYTHONPATH, imports the installed
#    package from there (extension module, stubs) and runs it.
file(REMOVE_RECURSE ${PREFIX})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD} --prefix ${PREFIX} OUTPUT_QUIET RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install ${BUILD} --prefix ${PREFIX} failed: ${rc}")
endif()
set(script [=[
import os, site, sys
prefix, rel = sys.argv[1], sys.argv[2]
target = os.path.join(prefix, rel)
assert os.path.isfile(os.path.join(target, "ilc", "_ilc.pyi")), os.listdir(target)
assert target in site.getsitepackages([prefix]), (target, site.getsitepackages([prefix]))
assert os.path.join("/usr/local", rel) in sys.path, (rel, sys.path)
site.addsitedir(target)
import ilc
assert os.path.dirname(ilc.__file__) == os.path.join(target, "ilc"), ilc.__file__
assert ilc.paper.motor_model(1).num == [0.0, 0.1]
assert ilc.summarize_model(ilc.paper.motor_model(1)).stable
print("installed and imported from", target)
]=])
set(ENV{PYTHONPATH} "")
execute_process(COMMAND ${PYTHON} -c "${script}" ${PREFIX} ${DIR} WORKING_DIRECTORY ${PREFIX}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message("${out}${err}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the installed package does not import: ${rc}")
endif()
