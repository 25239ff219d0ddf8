"""numba where it is installed: ``compiled`` for the entry points called from Python,
``jitable`` for the plain physics functions they call (which stay plain Python functions
when Python calls them). Without numba nothing is compiled and the plant runs interpreted."""
try:
    import numba
    from numba.extending import register_jitable as jitable
except ImportError:
    numba = None

    def jitable(function):
        return function


def compiled(function, nogil=True):
    """``function`` compiled (the machine code cached beside its module), or None without numba.
    ``nogil=False`` for the small per-tick functions: releasing the GIL costs more than they
    take to run."""
    return numba.njit(cache=True, nogil=nogil)(function) if numba is not None else None
