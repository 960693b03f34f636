"""mfi: flight of insect-scale flapping-wing robots.

Data flow: :mod:`mfi.morphology` -> :mod:`mfi.kinematics` -> :mod:`mfi.aero` -> :mod:`mfi.body`
-> :mod:`mfi.sim` -> averaging and identification -> control -> experiments.
"""

__version__ = "0.1.0"
