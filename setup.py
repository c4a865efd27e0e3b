"""Builds the Python package capwatch (python/) for `pip install --no-build-isolation .`.

The extension capwatch._capwatch is the CMake target capwatch_python: this script configures the
checkout with CMake (Ninja, Release; ccache when installed) into CAPWATCH_BUILD_DIR (default
build/python-package), builds that one target and copies the module into the wheel. Pointing
CAPWATCH_BUILD_DIR at an existing build folder (scripts/setup.sh uses build/) reuses it. The module
is built for the interpreter that runs pip (a virtual environment's base interpreter).
"""

import glob
import os
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = os.path.dirname(os.path.abspath(__file__))


class CMakeExtension(Extension):
    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build_dir = os.path.abspath(
            os.environ.get("CAPWATCH_BUILD_DIR", os.path.join(ROOT, "build", "python-package"))
        )
        python = getattr(sys, "_base_executable", None) or sys.executable
        configure = ["cmake", "-S", ROOT, "-B", build_dir, "-DCAPWATCH_BUILD_PYTHON=ON",
                     "-DPython3_EXECUTABLE=" + os.path.realpath(python)]
        if not os.path.exists(os.path.join(build_dir, "CMakeCache.txt")):
            # A folder of its own: only what the module needs.
            configure += ["-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
                          "-DCAPWATCH_BUILD_TESTS=OFF", "-DCAPWATCH_BUILD_BENCHMARKS=OFF"]
            if shutil.which("ccache"):
                configure.append("-DCMAKE_CXX_COMPILER_LAUNCHER=ccache")
        subprocess.check_call(configure, stdout=subprocess.DEVNULL)
        subprocess.check_call(["cmake", "--build", build_dir, "--target", "capwatch_python",
                               "--parallel", str(os.cpu_count() or 1)])
        built = glob.glob(os.path.join(build_dir, "python", "capwatch", "_capwatch*.so"))
        if len(built) != 1:
            raise RuntimeError("capwatch: expected one built module in %s, found %r"
                               % (build_dir, built))
        target = self.get_ext_fullpath(ext.name)
        os.makedirs(os.path.dirname(target), exist_ok=True)
        shutil.copyfile(built[0], target)


setup(
    packages=["capwatch"],
    package_dir={"": "python"},
    package_data={"capwatch": ["*.pyi", "py.typed"]},
    ext_modules=[CMakeExtension("capwatch._capwatch")],
    cmdclass={"build_ext": CMakeBuild},
    options={"build": {"build_base": os.path.join("build", "setuptools")},
             "egg_info": {"egg_base": os.path.join("build", "setuptools")}},
    zip_safe=False,
)
