"""The Python package offnet from the CMake build (pyproject.toml says how pip calls this).

The extension module and liboffnet.so are built by CMake, in OFFNET_BUILD_DIR when that names a
configured build tree (its `_offnet` target is brought up to date), else in build-pip/ here
(Release, without the tests). `cmake --install --component python_wheel` lays out the package:
offnet/ with _offnet*.so, liboffnet.so.0 beside it (found through the module's $ORIGIN RPATH), the
stubs and the bundled data. That tree is what the wheel holds."""

import os
import re
import shutil
import subprocess
import tempfile

from setuptools import Distribution, setup
from setuptools.command.build_py import build_py

HERE = os.path.dirname(os.path.abspath(__file__))


def project_version():
    """The version of project() in CMakeLists.txt: the one `offnet --version` prints."""
    text = open(os.path.join(HERE, "CMakeLists.txt")).read()
    found = re.search(r"project\(offnet VERSION ([0-9]+\.[0-9]+\.[0-9]+)", text)
    if not found:
        raise RuntimeError("CMakeLists.txt: no 'project(offnet VERSION X.Y.Z' line")
    return found.group(1)


def run(command):
    print("setup.py: " + " ".join(command), flush=True)
    subprocess.run(command, check=True)


def cmake_build_dir():
    given = os.environ.get("OFFNET_BUILD_DIR")
    if given:
        if not os.path.isfile(os.path.join(given, "CMakeCache.txt")):
            raise RuntimeError(f"OFFNET_BUILD_DIR={given}: not a configured CMake build tree (no CMakeCache.txt)")
        return os.path.abspath(given)
    build = os.path.join(HERE, "build-pip")
    run(["cmake", "-S", HERE, "-B", build, "-DCMAKE_BUILD_TYPE=Release", "-DOFFNET_BUILD_TESTS=OFF",
         "-DOFFNET_PYTHON=ON"])
    return build


def copy_package(staged, target):
    """staged/offnet -> target/offnet, the library's symlink chain as one file: liboffnet.so.0,
    the name the module asks for (a wheel stores no symlinks)."""
    shutil.rmtree(target, ignore_errors=True)
    os.makedirs(target)
    for name in os.listdir(staged):
        src = os.path.join(staged, name)
        if name.startswith("liboffnet.so") and name != "liboffnet.so.0":
            continue  # the versioned file liboffnet.so.0 points at
        if os.path.isdir(src):
            shutil.copytree(src, os.path.join(target, name))
        else:
            shutil.copy2(src, os.path.join(target, name), follow_symlinks=True)


class BuildWithCMake(build_py):
    def run(self):
        build = cmake_build_dir()
        jobs = os.environ.get("OFFNET_BUILD_JOBS", str(os.cpu_count() or 2))
        run(["cmake", "--build", build, "--target", "_offnet", "-j", jobs])
        with tempfile.TemporaryDirectory() as stage:
            run(["cmake", "--install", build, "--component", "python_wheel", "--prefix", stage])
            copy_package(os.path.join(stage, "offnet"), os.path.join(self.build_lib, "offnet"))


class BinaryDistribution(Distribution):
    """A platform wheel: the package holds compiled code."""

    def has_ext_modules(self):
        return True


setup(
    version=project_version(),
    packages=["offnet"],
    package_dir={"offnet": "python/offnet"},
    cmdclass={"build_py": BuildWithCMake},
    distclass=BinaryDistribution,
    zip_safe=False,
    # setuptools' own scratch (build/lib..., bdist...) away from CMake's build/.
    options={"build": {"build_base": os.path.join("build-pip", "setuptools")}, "egg_info": {"egg_base": "build-pip"}},
)
