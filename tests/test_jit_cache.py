"""numba's kernel cache is keyed on the package's sources (orderbench/jit_cache.py)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from orderbench import jit_cache


def _tree(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(textwrap.dedent(text), encoding="utf-8")
    return root


def test_digest_changes_with_any_source_and_only_with_sources(tmp_path):
    """Editing, adding or renaming a .py file changes the digest; other files do not."""
    root = _tree(tmp_path, {"a.py": "X = 1\n", "sub/b.py": "Y = 2\n"})
    first = jit_cache.source_digest([root])
    assert jit_cache.source_digest([root]) == first
    (root / "notes.txt").write_text("not a source")
    assert jit_cache.source_digest([root]) == first
    (root / "sub/b.py").write_text("Y = 3\n")
    edited = jit_cache.source_digest([root])
    assert edited != first
    (root / "sub/b.py").rename(root / "sub/c.py")
    assert jit_cache.source_digest([root]) != edited


def test_configure_uses_a_digest_directory_and_prunes_old_ones(tmp_path, monkeypatch):
    """The cache goes under XDG_CACHE_HOME/orderbench/numba/<digest>; of the others, the
    latest KEEP_DIGESTS - 1 stay, and older ones only while used recently."""
    import numba

    monkeypatch.setattr(numba.config, "CACHE_DIR", numba.config.CACHE_DIR)  # restored after
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.delenv(jit_cache._MARKER, raising=False)
    home = tmp_path / "orderbench" / "numba"
    for k in range(jit_cache.KEEP_DIGESTS + 2):
        old = home / f"old{k}"
        old.mkdir(parents=True)
        os.utime(old, (1000 + k, 1000 + k))  # unused since 1970
    (home / "in-use-elsewhere").mkdir()  # just used by another checkout: never deleted
    directory = jit_cache.configure()
    assert directory == home / jit_cache.source_digest(jit_cache._package_roots())
    assert os.environ["NUMBA_CACHE_DIR"] == str(directory)
    kept = sorted(p.name for p in home.iterdir())
    newest_old = [f"old{k}" for k in range(jit_cache.KEEP_DIGESTS + 2)][-(jit_cache.KEEP_DIGESTS - 1):]
    assert kept == sorted([directory.name, "in-use-elsewhere", *newest_old[1:]])
    # A child process (a harness worker) inherits the directory and finds the same one.
    assert jit_cache.configure() == directory


def test_a_cache_directory_the_user_chose_is_left_alone(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    monkeypatch.delenv(jit_cache._MARKER, raising=False)
    assert jit_cache.configure() is None
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")


def test_kernels_are_cached_under_the_digest_directory(tmp_path):
    """In a new process, a built-in solver's kernel caches where configure() points."""
    probe = textwrap.dedent("""
        import os, numba
        import orderbench
        from orderbench.solvers.tsp import construct
        kernels = [v for v in vars(construct).values()
                   if isinstance(v, numba.core.registry.CPUDispatcher) and v._cache is not None]
        print(os.environ["NUMBA_CACHE_DIR"])
        print(numba.config.CACHE_DIR)
        print(len(kernels), all(k._cache._cache_path.startswith(numba.config.CACHE_DIR)
                                for k in kernels))
    """)
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", jit_cache._MARKER)}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env,
                         timeout=300, check=True).stdout.split("\n")
    expected = tmp_path / "orderbench" / "numba" / jit_cache.source_digest(jit_cache._package_roots())
    assert out[0] == out[1] == str(expected)
    count, all_there = out[2].split()
    assert int(count) >= 2 and all_there == "True"


_CALLER = """
    import numba
    from callee import value

    @numba.njit(cache=True)
    def doubled():
        return 2 * value()
"""
_RUN = """
    import os, sys
    sys.path.insert(0, {root!r})
    if {keyed}:
        from orderbench import jit_cache
        from pathlib import Path
        os.environ["NUMBA_CACHE_DIR"] = str(Path({cache!r}) / jit_cache.source_digest([Path({root!r})]))
    else:
        os.environ["NUMBA_CACHE_DIR"] = {cache!r}
    from caller import doubled
    print(doubled())
"""


@pytest.mark.parametrize("keyed", [False, True])
def test_a_changed_callee_is_seen_only_with_the_keyed_cache(tmp_path, keyed):
    """The failure this module prevents: numba keeps a caller's cached code when a jitted
    function it calls, in another file, changes. Keyed on the sources, the change is seen."""
    root = _tree(tmp_path / "src", {"caller.py": _CALLER,
                                   "callee.py": "import numba\n\n@numba.njit(cache=True)\n"
                                                "def value():\n    return 1\n"})
    run = textwrap.dedent(_RUN).format(root=str(root), cache=str(tmp_path / "cache"), keyed=keyed)
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", jit_cache._MARKER)}

    def doubled() -> str:
        done = subprocess.run([sys.executable, "-c", run], capture_output=True, text=True,
                              env=env, timeout=300, check=True)
        return done.stdout.strip()

    assert doubled() == "2"
    (root / "callee.py").write_text("import numba\n\n@numba.njit(cache=True)\n"
                                    "def value():\n    return 21\n", encoding="utf-8")
    # Without the keyed directory numba runs the caller's stale machine code.
    assert doubled() == ("42" if keyed else "2")
