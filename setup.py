"""The package list is derived from the tree, never kept by hand.

The repository root is the ``robotask`` package (``package-dir`` in pyproject.toml), so every folder below it that
holds an ``__init__.py`` is a sub-package, except those that are not part of the installed tool (tests,
benchmarks, build outputs). Being in the root, this file is also a module of the package, like every other ``.py``
file there: importing it does nothing; setuptools runs it as ``__main__``.
"""

if __name__ == "__main__":
    from setuptools import find_packages, setup

    NOT_INSTALLED = ["tests", "tests.*", "bench", "bench.*", "build", "build.*", "dist", "dist.*"]
    setup(packages=["robotask", *(f"robotask.{name}" for name in find_packages(where=".", exclude=NOT_INSTALLED))])
