"""Packages the built tree of build/python: the Python layer, the native module already built
by CMake (rehab/lib/_rehab*.so) and the install layout beside it (rehab/bin/rehab for a sweep's
child runs, rehab/share/rehab/devices), found at run time relative to the module."""
import os

from setuptools import setup
from setuptools.dist import Distribution

HERE = os.path.dirname(os.path.abspath(__file__))


class BinaryDistribution(Distribution):
    """The wheel holds a compiled module: tag it for this platform and Python."""

    def has_ext_modules(self):
        return True


def package_files():
    root = os.path.join(HERE, "rehab")
    files = []
    for sub in ("lib", "bin", "share"):
        for folder, _, names in os.walk(os.path.join(root, sub)):
            for n in names:
                if not n.endswith((".py", ".pyc")):
                    files.append(os.path.relpath(os.path.join(folder, n), root))
    if not any(f.startswith("lib" + os.sep + "_rehab") for f in files):
        raise SystemExit("rehab/lib/_rehab*.so is missing: build the CMake target _rehab first")
    return files


def version():
    with open(os.path.join(HERE, "rehab", "VERSION")) as f:
        return f.read().strip()


setup(
    version=version(),
    packages=["rehab", "rehab.lib"],
    package_data={"rehab": package_files()},
    distclass=BinaryDistribution,
    zip_safe=False,
)
