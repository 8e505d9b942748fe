"""mas._numba_cache: processes that compile different signatures of one cached kernel at once keep
numba's on-disk cache consistent (each signature its own entry, loaded back by a later process)."""
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import mas._numba_cache

ROOT = Path(__file__).resolve().parents[1]
needs_flock = pytest.mark.skipif(mas._numba_cache.fcntl is None, reason="the lock is POSIX flock")

KERNEL = textwrap.dedent("""
    from numba import njit

    @njit(cache=True)
    def twice(x):
        return x + x
""")

# A compiling process: the lock (unless told not to), then a pause after each index read, so that
# both processes have read the index before either writes it back: numba's race, made certain.
COMPILER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    if sys.argv[2] == "locked":
        import mas._numba_cache
        assert mas._numba_cache.install()
    from numba.core.caching import IndexDataCacheFile
    read = IndexDataCacheFile._load_index
    def slow_read(self):
        out = read(self)
        time.sleep(1.0)
        return out
    IndexDataCacheFile._load_index = slow_read
    go = Path(sys.argv[3])
    while not go.exists():
        time.sleep(0.01)
    import kernel
    print(kernel.twice(2 if sys.argv[1] == "int" else 1.5))
""")

READER = textwrap.dedent("""
    import json
    import kernel
    out = [kernel.twice(2), kernel.twice(1.5)]
    stats = kernel.twice.stats
    print(json.dumps({"out": out, "hits": sum(stats.cache_hits.values()),
                      "misses": sum(stats.cache_misses.values())}))
""")


def _run_race(tmp_path: Path, mode: str) -> dict:
    (tmp_path / "kernel.py").write_text(KERNEL)
    (tmp_path / "compiler.py").write_text(COMPILER)
    (tmp_path / "reader.py").write_text(READER)
    env = dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{ROOT}")
    env.pop("NUMBA_CACHE_DIR", None)
    env.pop("NUMBA_DISABLE_JIT", None)
    go = tmp_path / "go"
    procs = [subprocess.Popen([sys.executable, str(tmp_path / "compiler.py"), kind, mode, str(go)], cwd=tmp_path,
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for kind in ("int", "float")]
    go.touch()
    for p in procs:
        out, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    reader = subprocess.run([sys.executable, str(tmp_path / "reader.py")], cwd=tmp_path, env=env,
                            capture_output=True, text=True, timeout=120)
    assert reader.returncode == 0, reader.stderr
    return json.loads(reader.stdout.strip().splitlines()[-1])


@needs_flock
def test_concurrent_compiles_of_two_signatures_both_land_in_the_cache(tmp_path):
    result = _run_race(tmp_path, "locked")
    # both signatures load from the cache (unlocked, both processes take data file 1 and the index
    # keeps one key: the reader then gets 1 hit and 1 miss)
    assert result == {"out": [4, 3.0], "hits": 2, "misses": 0}
    names = sorted(p.name for p in (tmp_path / "__pycache__").glob("kernel.twice-*.nbc"))
    assert len(names) == 2, names


@needs_flock
def test_install_is_idempotent_and_wraps_numbas_cache_file():
    import mas._numba_cache as lock   # (importing mas installs it)
    from numba.core.caching import IndexDataCacheFile

    save = IndexDataCacheFile.save
    assert getattr(save, "__mas_locked__", False)
    assert lock.install() and IndexDataCacheFile.save is save   # a second install wraps nothing twice


@needs_flock
def test_lock_steps_aside_where_there_can_be_none(tmp_path, monkeypatch):
    """A cache folder where no lock file can be made, or a file system without locks: numba goes on
    unlocked rather than failing to compile."""
    import mas._numba_cache as lock

    ran = []
    with lock._locked(str(tmp_path / "missing"), exclusive=True):
        ran.append("no folder")

    def refuse(fd, op):
        raise OSError(37, "No locks available")
    monkeypatch.setattr(lock.fcntl, "flock", refuse)
    with lock._locked(str(tmp_path), exclusive=False):
        ran.append("no locks")
    assert ran == ["no folder", "no locks"]
