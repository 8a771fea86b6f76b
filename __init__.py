"""robotask: tell a simulated robot what to fetch, in words."""

from robotask.core.registration import register_when_gymnasium_loads
from robotask.core.version import VERSION as __version__

__all__ = ["__version__"]

register_when_gymnasium_loads()
