"""robotask: tell a simulated robot what to fetch, in words."""

__version__ = "0.1.0"

from robotask.core.registration import register_when_gymnasium_loads

register_when_gymnasium_loads()
