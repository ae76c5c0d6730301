"""One NetCDF/HDF5 lock per process, whichever process opened a file.

Neither netCDF-C nor HDF5, as the netCDF4 wheels build them, may be called from two threads
at once: xarray serialises its calls on per-process locks (``HDF5_LOCK`` and ``NETCDFC_LOCK``
of :mod:`xarray.backends.locks`). A lazy dataset carries its lock as a *token*, and xarray
draws each process's token at random. So a dataset opened in one process (a cluster's client)
and read in another (a worker) locks there on a lock of its own, not on the one that process's
own files use. Two threads of the worker then call HDF5 at once (its task thread opening a
file, its event-loop thread closing the files of a dataset it has just released) and HDF5
fails with "NetCDF: HDF error" or "Can't open HDF5 attribute", or corrupts its heap: 3 of 100
reads on two workers of three monthly files that they had opened and released just before
(xarray 2026.9, netCDF4 1.7.6); none of 150 with this module.

:func:`share_locks` gives xarray's locks the same token in every process. The modules that
read NetCDF (:mod:`~owm_panel.metocean`, :mod:`~owm_panel.vessel`; the others import those)
call it when they are imported, on the client and on every worker that unpickles one of the
project's tasks: wherever a file was opened, its reads, writes and closes in a process wait
for that process's one lock. :data:`LOCK` is it, for the project's own calls to netCDF4.
"""

from __future__ import annotations

import threading

from xarray.backends import locks
from xarray.backends.netCDF4_ import NETCDF4_PYTHON_LOCK

#: The tokens of xarray's locks in every process that has called :func:`share_locks`.
TOKENS = {"HDF5_LOCK": "owm_panel:hdf5", "NETCDFC_LOCK": "owm_panel:netcdf-c"}

_SHARING = threading.Lock()


def share_locks() -> None:
    """Give xarray's per-process HDF5 and netCDF-C locks fixed tokens (:data:`TOKENS`), so
    that a lock unpickled from another process is this process's own. Idempotent.

    A lock of those tokens already unpickled here (a dataset that arrived before this module
    was imported) is adopted, not replaced: every holder of either token waits for one lock.
    """
    with _SHARING:
        for name, token in TOKENS.items():
            lock = getattr(locks, name)
            if lock.token == token:
                continue
            with lock.lock:  # nobody is inside the library on the old lock while it changes
                # ``_locks`` is a WeakValueDictionary: keep the adopted lock on ``lock``
                lock.lock = locks.SerializableLock._locks.setdefault(token, lock.lock)
                lock.token = token


#: The locks xarray's netCDF4 backend holds for its calls (netCDF-C, then HDF5): held around
#: the project's own calls to netCDF4.
LOCK = NETCDF4_PYTHON_LOCK
