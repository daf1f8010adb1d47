"""fprlog.jit: the on-disk kernel cache across processes, and what happens when it fails.

Each test runs fresh Python processes on a tiny kernel in a module of its own (so that a
compile costs a fraction of a second) with ``FPRLOG_CACHE_DIR`` in the test's folder,
and reads back what the process saw: the result, its cache hits and misses, and the
warnings of the ``fprlog.jit`` logger.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

KERNEL = textwrap.dedent('''
    from fprlog.jit import njit

    @njit(nogil=True)
    def triple_sum(x):
        s = 0.0
        for v in x:
            s += 3.0 * v
        return s
''')

RUN = textwrap.dedent('''
    import json, logging, sys
    import numpy as np
    records = []
    class H(logging.Handler):
        def emit(self, r):
            records.append(r.getMessage())
    logging.getLogger("fprlog.jit").addHandler(H())
    sys.path.insert(0, sys.argv[1])
    import tinykernel
    from fprlog.jit import compile_stats
    value = tinykernel.triple_sum(np.arange(4.0))
    st = compile_stats()["tinykernel.triple_sum"]
    print(json.dumps({"value": value, "hits": st["cache_hits"], "misses": st["cache_misses"],
                      "warnings": records}))
''')


def _module(tmp_path: Path, source: str = KERNEL) -> Path:
    mod = tmp_path / "mod"
    mod.mkdir(exist_ok=True)
    (mod / "tinykernel.py").write_text(source)
    return mod


def _start(mod: Path, cache: Path) -> subprocess.Popen:
    env = {**os.environ, "FPRLOG_CACHE_DIR": str(cache)}
    return subprocess.Popen([sys.executable, "-c", RUN, str(mod)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _finish(proc: subprocess.Popen) -> dict:
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    return json.loads(out.strip().splitlines()[-1])


def _run(mod: Path, cache: Path) -> dict:
    return _finish(_start(mod, cache))


def test_a_second_process_loads_the_kernel_from_the_cache(tmp_path):
    mod, cache = _module(tmp_path), tmp_path / "cache"
    first = _run(mod, cache)
    assert (first["value"], first["misses"], first["hits"]) == (18.0, 1, 0)
    second = _run(mod, cache)
    assert (second["value"], second["misses"], second["hits"]) == (18.0, 0, 1)
    assert first["warnings"] == second["warnings"] == []
    # the cache lives where FPRLOG_CACHE_DIR says, in a folder per numba and Python version
    assert list(cache.glob("numba-*-py*/tinykernel/*.nbi"))


def test_a_changed_source_compiles_anew_whatever_its_modification_time(tmp_path):
    mod, cache = _module(tmp_path), tmp_path / "cache"
    _run(mod, cache)
    path = mod / "tinykernel.py"
    stat = path.stat()
    path.write_text(KERNEL.replace("3.0 * v", "4.0 * v"))
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns))   # same mtime, new content
    changed = _run(mod, cache)
    assert (changed["value"], changed["misses"], changed["hits"]) == (24.0, 1, 0)


def test_two_processes_compiling_at_once_leave_a_usable_cache(tmp_path):
    mod, cache = _module(tmp_path), tmp_path / "cache"
    a, b = _start(mod, cache), _start(mod, cache)
    ra, rb = _finish(a), _finish(b)
    assert ra["value"] == rb["value"] == 18.0
    assert ra["warnings"] == rb["warnings"] == []
    after = _run(mod, cache)
    assert (after["value"], after["misses"], after["hits"]) == (18.0, 0, 1)


def test_an_unwritable_cache_folder_compiles_in_memory_with_one_warning(tmp_path):
    """A cache path under a regular file cannot be created, root or not."""
    mod = _module(tmp_path)
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    got = _run(mod, blocker / "cache")
    assert got["value"] == 18.0 and got["misses"] == 1
    assert len(got["warnings"]) == 1
    assert "cannot be used" in got["warnings"][0] and "compiling in memory" in got["warnings"][0]


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0,
                    reason="root writes into a read-only folder (the case above covers root)")
def test_a_read_only_cache_folder_compiles_in_memory_with_one_warning(tmp_path):
    mod, cache = _module(tmp_path), tmp_path / "cache"
    cache.mkdir()
    cache.chmod(0o555)
    try:
        got = _run(mod, cache)
    finally:
        cache.chmod(0o755)
    assert got["value"] == 18.0 and len(got["warnings"]) == 1


@pytest.mark.parametrize("what", ["index", "data"])
def test_a_corrupt_cache_file_compiles_in_memory_with_one_warning(tmp_path, what):
    mod, cache = _module(tmp_path), tmp_path / "cache"
    _run(mod, cache)
    pattern = "*.nbi" if what == "index" else "*.nbc"
    files = list(cache.rglob(pattern))
    assert files
    for f in files:
        f.write_bytes(b"\x80\x04garbage, not a pickle" * 3)
    got = _run(mod, cache)
    assert got["value"] == 18.0
    assert len(got["warnings"]) == 1 and "compiling in memory" in got["warnings"][0]


def test_njit_refuses_numbas_own_cache_flag():
    from fprlog.jit import njit

    with pytest.raises(TypeError, match="own cache"):
        njit(cache=True)


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    from fprlog.jit import CACHE_ENV, cache_dir

    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "x"))
    assert cache_dir().parent == tmp_path / "x"
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir().parent == tmp_path / "xdg" / "fprlog"
