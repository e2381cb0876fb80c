"""The process's kept libraries (suspension/codegen/library_cache.py, ``kept``): one load per
definition, again when the compiler, the cache folder or the file on disk changes."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from suspension.codegen import library_cache
from suspension.codegen.compiler import CompilerNotFound
from suspension.lru import LeastRecentlyUsed


@pytest.fixture
def loads(monkeypatch, tmp_path):
    """A load that counts its calls and 'builds' a file in the cache folder in use."""
    monkeypatch.setattr(library_cache, "_KEPT", LeastRecentlyUsed(32))
    monkeypatch.setenv(library_cache.CACHE_ENV, str(tmp_path / "a"))
    monkeypatch.setenv("CC", "cc")
    calls: list[Path] = []

    def load():
        folder = library_cache.cache_dir("mpc")
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"lib{len(calls)}.so"  # each build its own file
        path.write_bytes(b"x" * 10)
        calls.append(path)
        return library_cache.BuildInfo(path, False, 1.5, 0.4), object()

    return calls, load


def test_a_key_loaded_once_is_handed_out_again_as_cached(loads):
    calls, load = loads
    info, first = library_cache.kept(("step", 1), load, kind="mpc")
    assert not info.cached and info.build_s == 1.5
    again, second = library_cache.kept(("step", 1), load, kind="mpc")
    assert len(calls) == 1 and second is first
    assert again.cached and again.build_s == 0.0 and again.codegen_s == 0.0
    assert again.path == info.path
    library_cache.kept(("step", 2), load, kind="mpc")  # another definition
    assert len(calls) == 2
    library_cache.kept(None, load, kind="mpc")  # no key: nothing kept
    library_cache.kept(None, load, kind="mpc")
    assert len(calls) == 4


def test_a_changed_file_folder_or_compiler_loads_again(loads, monkeypatch, tmp_path):
    calls, load = loads
    info, _ = library_cache.kept("k", load, kind="mpc")
    stat = info.path.stat()
    os.utime(info.path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))  # rebuilt on disk
    info, _ = library_cache.kept("k", load, kind="mpc")
    assert len(calls) == 2
    info.path.unlink()  # removed
    library_cache.kept("k", load, kind="mpc")
    assert len(calls) == 3
    monkeypatch.setenv(library_cache.CACHE_ENV, str(tmp_path / "b"))
    library_cache.kept("k", load, kind="mpc")
    assert len(calls) == 4 and calls[-1].parent == tmp_path / "b"
    library_cache.kept("k", load, kind="mpc", directory=tmp_path / "b")  # the same folder
    assert len(calls) == 4
    monkeypatch.setenv("CC", "gcc")
    library_cache.kept("k", load, kind="mpc")
    assert len(calls) == 5
    monkeypatch.setenv("CC", "/nonexistent/cc")
    with pytest.raises(CompilerNotFound):  # what the build would say, not a kept library
        library_cache.kept("k", load, kind="mpc")


def test_only_the_most_recently_used_are_kept(loads, monkeypatch):
    calls, load = loads
    monkeypatch.setattr(library_cache, "_KEPT", LeastRecentlyUsed(2))
    for key in ("a", "b", "a", "c"):  # "a" used again before "c" comes in: "b" goes
        library_cache.kept(key, load, kind="mpc")
    assert len(calls) == 3
    library_cache.kept("a", load, kind="mpc")
    assert len(calls) == 3
    library_cache.kept("b", load, kind="mpc")
    assert len(calls) == 4
