"""A file lock around numba's on-disk cache, so that processes compiling at once cannot mix it up.

numba's cache (``cache=True``) keeps one index per function, mapping each compiled signature to a
numbered data file. Saving a new signature reads the index, takes the first free number, writes the
index back, then writes the data, with no lock between processes. Two processes that compile different
signatures of one function at once (Ray workers on a clean cache, each reaching a different number of
modules or obs dtype first) can then both take number 1. The index keeps one of their keys and the data
file the other's code. A later process loads that code for the wrong signature: a compile error at
best ("Function type returns ... but resty ..."), wrong code at worst. Loading can also read an index
that already names a data file still holding an older version. The numba developers suggest a file
lock (numba/numba#10128); this is one, until numba takes it in.

``install()`` wraps ``IndexDataCacheFile.save`` in an exclusive ``flock`` and ``load`` in a shared one, on
one lock file per cache directory. It costs nothing between compiles: the cache is only touched when a
signature is compiled or loaded. Where ``fcntl`` is missing (Windows) or numba's cache class has changed
shape, it leaves numba as it is. ``mas`` installs it on import, before any of its kernels compile.
"""
from __future__ import annotations

import contextlib
import functools
import os

LOCK_NAME = ".mas-numba-cache.lock"

try:
    import fcntl
except ImportError:   # not POSIX: numba stays unlocked
    fcntl = None


@contextlib.contextmanager
def _locked(directory: str, exclusive: bool):
    """Hold the directory's cache lock; where there can be none (a read-only directory, a file system
    without locks) go on without it, as numba alone would."""
    try:
        fd = os.open(os.path.join(directory, LOCK_NAME), os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        except OSError:   # a file system without locks (e.g. some NFS mounts): as numba alone
            pass
        yield
    finally:
        os.close(fd)   # (closing releases the lock)


def _wrap(method, exclusive: bool):
    @functools.wraps(method)
    def locked(self, *args, **kwargs):
        directory = getattr(self, "_cache_path", None)
        if directory is None:   # a numba whose cache file keeps its directory elsewhere: unlocked
            return method(self, *args, **kwargs)
        with _locked(directory, exclusive):
            return method(self, *args, **kwargs)
    locked.__mas_locked__ = True
    return locked


def install() -> bool:
    """Lock numba's cache index for this process (idempotent); returns whether the lock is in place."""
    if fcntl is None:
        return False
    try:
        from numba.core.caching import IndexDataCacheFile
    except ImportError:
        return False
    save, load = getattr(IndexDataCacheFile, "save", None), getattr(IndexDataCacheFile, "load", None)
    if save is None or load is None or not hasattr(IndexDataCacheFile, "_load_index"):
        return False
    if getattr(save, "__mas_locked__", False):
        return True
    IndexDataCacheFile.save = _wrap(save, exclusive=True)
    IndexDataCacheFile.load = _wrap(load, exclusive=False)
    return True
