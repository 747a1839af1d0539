"""brume: the pure-CPU reference implementation and numerical oracle of Giroud (2012), from
Python. The functions live in the extension module `brume._brume` (built from src/python by
maturin); this package re-exports them, and `__init__.pyi` types them."""

from ._brume import *  # noqa: F401,F403
from ._brume import BrumeError, __version__  # noqa: F401
