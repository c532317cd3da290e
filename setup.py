"""Builds the Python module with the project's CMake (see pyproject.toml).

HANDTRACK_PREBUILT=DIR takes the module a CMake build tree already made (scripts/setup.sh
installs the one it built that way) instead of building it again.
"""
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        target = Path(self.get_ext_fullpath(ext.name))
        build = os.environ.get("HANDTRACK_PREBUILT")
        if build:
            build = Path(build).resolve()
        else:
            build = Path(self.build_temp).resolve() / "cmake"
            subprocess.run(["cmake", "-S", str(ROOT), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
                            "-DHANDTRACK_BUILD_TESTS=OFF", "-DHANDTRACK_BUILD_BENCHMARKS=OFF",
                            f"-DPython3_EXECUTABLE={sys.executable}"], check=True)
            subprocess.run(["cmake", "--build", str(build), "--target", "_handtrack", "-j", str(os.cpu_count() or 2)],
                           check=True)
        # This interpreter's module: a build tree may hold one for another Python as well.
        built = build / "python" / "handtrack" / ("_handtrack" + sysconfig.get_config_var("EXT_SUFFIX"))
        if not built.is_file():
            sys.exit(f"setup.py: no {built.name} in {built.parent} (built for another Python, or without pybind11-dev?)")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(built, target)
        # The palm detector's network (Apache-2.0, with its licence) goes with the module.
        shutil.copytree(ROOT / "models" / "palm_detection", target.parent / "models" / "palm_detection",
                        dirs_exist_ok=True)


setup(
    packages=["handtrack"],
    package_dir={"handtrack": "python/handtrack"},
    ext_modules=[Extension("handtrack._handtrack", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
    zip_safe=False,
    # Not ./build: that is the CMake build tree of scripts/setup.sh.
    options={"build": {"build_base": "build-pip"}},
)
