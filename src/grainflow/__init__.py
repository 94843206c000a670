"""grainflow: Haff's kinetic grain-flow model for rapid flow in a vertical channel.

Public API::

    import grainflow
    sol = grainflow.solve(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.69)
    sol.pressure, sol.shear_band_thickness, sol.to_dict()
"""

import contextlib
import os
import tempfile
from pathlib import Path

from .errors import InputError, SolverError


def _can_write(folder, mode=0o777) -> bool:
    """Whether numba can keep a cache in ``folder``: the test numba itself makes (create it, write a file in it)."""
    try:
        os.makedirs(folder, mode=mode, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def _own_folder(folder) -> bool:
    """``folder`` is writable and, in a shared temporary folder, this user's alone (a cache holds pickles)."""
    if not _can_write(folder, mode=0o700):
        return False
    if not hasattr(os, "getuid"):
        return True
    st = os.stat(folder)
    return st.st_uid == os.getuid() and not st.st_mode & 0o022


def _kernel_cache_folders() -> list[Path]:
    """Where the numba kernels are cached when the package folder is not writable, in order of preference."""
    home = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    user = os.getuid() if hasattr(os, "getuid") else os.environ.get("USERNAME", "user")
    return [Path(home) / "grainflow" / "numba", Path(tempfile.gettempdir()) / f"grainflow-numba-{user}"]


@contextlib.contextmanager
def _kernel_cache():
    """Decorate the ``@njit(cache=True)`` kernels with a cache folder that can be written.

    numba keeps its cache next to the source (``steady/__pycache__``); where that is not
    writable (a read-only site-packages) and ``NUMBA_CACHE_DIR`` is not set, the kernels of
    grainflow alone are cached in the first writable folder of :func:`_kernel_cache_folders`
    (numba's own fallback, ``~/.cache/numba``, makes ``import grainflow`` fail outright
    when the home folder is not writable either). With no writable folder at all, they are
    compiled in memory, in every process. numba reads the folder when a function is
    decorated, so the setting is restored after the import.
    """
    from numba.core import config, dispatcher

    if config.CACHE_DIR or _can_write(Path(__file__).parent / "steady" / "__pycache__"):
        yield
        return
    folder = next((f for f in _kernel_cache_folders() if _own_folder(f)), None)
    if folder is not None:
        saved, config.CACHE_DIR = config.CACHE_DIR, str(folder)
        try:
            yield
        finally:
            config.CACHE_DIR = saved
        return
    saved = dispatcher.Dispatcher.__dict__.get("enable_caching")
    if saved is None:  # a numba without that hook: leave it as it is
        yield
        return
    dispatcher.Dispatcher.enable_caching = lambda self: None  # numba would raise "no locator available"
    try:
        yield
    finally:
        dispatcher.Dispatcher.enable_caching = saved


with _kernel_cache():
    from .problem import ChannelProblem
    from .solution import PROFILES, SCALARS, ChannelSolution, solve, solve_steady
    from .steady import DEFAULT_METHOD, METHODS, PrincipalMode
    from .steady import asymmetric as _asymmetric  # noqa: F401 (imported later otherwise: its kernels too)

__version__ = "0.3.0"

__all__ = [
    "ChannelProblem",
    "ChannelSolution",
    "PrincipalMode",
    "InputError",
    "SolverError",
    "METHODS",
    "DEFAULT_METHOD",
    "SCALARS",
    "PROFILES",
    "solve",
    "solve_steady",
]
