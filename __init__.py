"""robotask: tell a simulated robot what to fetch, in words."""

__version__ = "0.1.0"
