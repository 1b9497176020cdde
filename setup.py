"""Builds the extension module ilc._ilc with the project's CMake (python/CMakeLists.txt) for the
interpreter running this script; pyproject.toml holds the metadata. Needs cmake, a C++20
compiler, pybind11 (Debian pybind11-dev), Eigen, yaml-cpp and SQLite (scripts/install-deps.sh).
The CMake build directory is build/pip/ (set CMAKE_BUILD_PARALLEL_LEVEL for parallel jobs)."""

import os
import pathlib
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = pathlib.Path(__file__).resolve().parent


class CMakeExtension(Extension):
    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build = ROOT / "build" / "pip" / f"py{sys.version_info.major}{sys.version_info.minor}"
        subprocess.run(["cmake", "-S", str(ROOT), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
                        f"-DPython3_EXECUTABLE={sys.executable}", "-DILC_BUILD_PYTHON=ON", "-DILC_BUILD_APP=ON",
                        "-DILC_BUILD_TESTS=OFF", "-DILC_BUILD_BENCHMARKS=OFF", "-DILC_BUILD_EXAMPLES=OFF",
                        "-DILC_BUILD_ROBOT=OFF"], check=True)
        env = dict(os.environ)
        env.setdefault("CMAKE_BUILD_PARALLEL_LEVEL", "2")
        subprocess.run(["cmake", "--build", str(build), "--target", "ilc_python"], check=True, env=env)
        built = next((build / "python" / "ilc").glob("_ilc*.so"))
        target = pathlib.Path(self.get_ext_fullpath(ext.name))
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(built, target)


# Everything setuptools writes goes below build/pip/ (ignored by git), not into the source tree.
BASE = ROOT / "build" / "pip"
BASE.mkdir(parents=True, exist_ok=True)
setup(ext_modules=[CMakeExtension("ilc._ilc")], cmdclass={"build_ext": CMakeBuild},
      options={"build": {"build_base": str(BASE / "setuptools")}, "egg_info": {"egg_base": str(BASE)}})
