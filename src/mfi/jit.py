"""numba's decorators for the package's kernels, with the kernel cache configured first.

Every kernel module takes ``njit`` (and ``prange``) from here, not from numba::

    from mfi.jit import njit

so that the first import of any kernel module points numba's cache at
``<numba cache>/<kernel hash>`` (:func:`mfi.codehash.configure_numba_cache`) before the first
kernel is decorated; importing :mod:`mfi`, the preset parser or the CLI configures and hashes
nothing.  ``njit`` is numba's own: the kernels compile exactly as with ``from numba import njit``.
"""

from numba import njit, prange

from mfi.codehash import configure_numba_cache

__all__ = ["njit", "prange"]

# numba reads its cache directory when a cached function is decorated, so this must run before
# the importing module decorates anything: on this module's first import
configure_numba_cache()
