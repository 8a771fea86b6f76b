"""The package list is derived from the tree, never kept by hand.

The repository root is the ``robotask`` package (``package-dir`` in pyproject.toml), so every folder below it that
holds an ``__init__.py`` is a sub-package, except those that are not part of the installed tool (tests,
benchmarks, build outputs); this file itself is not a module of the package.
"""

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py

NOT_INSTALLED = ["tests", "tests.*", "bench", "bench.*", "build", "build.*", "dist", "dist.*"]


class BuildPy(build_py):
    """Leaves this build script out of the root package."""

    def find_package_modules(self, package, package_dir):  # noqa: D102 (setuptools' signature)
        modules = super().find_package_modules(package, package_dir)
        return [m for m in modules if not (package == "robotask" and m[1] == "setup")]


setup(
    packages=["robotask", *(f"robotask.{name}" for name in find_packages(where=".", exclude=NOT_INSTALLED))],
    cmdclass={"build_py": BuildPy},
)
