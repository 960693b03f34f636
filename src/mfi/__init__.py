"""mfi: flight of insect-scale flapping-wing robots.

Data flow: :mod:`mfi.morphology` -> :mod:`mfi.kinematics` -> :mod:`mfi.aero` -> :mod:`mfi.body`
-> :mod:`mfi.sim` (with :mod:`mfi.disturbances`, :mod:`mfi.sensing`) -> averaging and
identification -> control -> experiments (``docs/architecture.md``: the floors and the data
flow).  Importing the package runs nothing but this: no environment variable is set and nothing
is hashed until a kernel module is imported (:mod:`mfi.jit`).
"""

from mfi._version import __version__

__all__ = ["__version__"]
