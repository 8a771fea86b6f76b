"""robotask's version, where every part of the package can read it (the package's ``__version__`` is this one;
pyproject.toml gives the same number, and a test holds the two equal)."""

VERSION = "0.1.0"
