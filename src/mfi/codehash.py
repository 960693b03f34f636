"""The code version: a hash of every source file of the package, and the numba cache keyed by it.

``code_version()`` is part of every on-disk key (identified models, Monte Carlo manifests), so an
edit to any module, preset or kernel invalidates them.  The compiled kernels are cached by numba
in ``<numba cache>/<kernel hash>``, where ``<numba cache>`` is ``$MFI_NUMBA_CACHE_DIR`` or
``~/.cache/mfi/numba`` and the kernel hash covers the modules the compiled code can reach
(:func:`kernel_sources`: the modules that define compiled functions, and those that bind the
constants, compiled functions and registries they use, followed by name): numba itself only
checks the file that defines a function, not the files it calls into or whose globals it freezes
as constants, so without this a changed source could load a stale compiled kernel.  An edit to a
module no kernel can reach (the preset parser, the CLI, the sensors, the experiments, plotting)
keeps the compiled kernels.  Old hash directories are left behind; delete ``~/.cache/mfi/numba``
to reclaim the space.

Nothing here runs at import.  :func:`configure_numba_cache` runs once, when :mod:`mfi.jit` (where
every kernel module takes its decorator) is first imported, before the first kernel is
decorated.  A cache directory that cannot be written (a file in its place, a read-only folder) is
noticed then: one warning line on stderr names the variable, and the kernels are cached in a
folder under the system's temporary directory instead.  numba itself would silently fall back to
``__pycache__`` beside the installed sources.

This module imports nothing of the package but :mod:`mfi._version` and :mod:`mfi.kernel_reach`
(which import nothing of it), so that :mod:`mfi.jit` can use it before any kernel is compiled.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
from functools import cache
from pathlib import Path

from mfi._version import __version__
from mfi.kernel_reach import reachable_sources

__all__ = ["source_hash", "kernel_sources", "kernel_hash", "code_version", "numba_cache_dir",
           "configure_numba_cache", "kernels_cold", "usable_dir", "fallback_dir"]

_PACKAGE = Path(__file__).resolve().parent
_SUFFIXES = (".py", ".toml")
_configured: Path | None = None


def _sources(root: Path) -> list[Path]:
    return [p for p in sorted(root.rglob("*"))
            if p.suffix in _SUFFIXES and p.is_file() and "__pycache__" not in p.parts]


def _digest(root: Path, files) -> str:
    h = hashlib.sha256()
    for p in files:
        h.update(p.relative_to(root).as_posix().encode() + b"\0")
        h.update(p.read_bytes() + b"\0")
    return h.hexdigest()


def source_hash(root: str | Path | None = None) -> str:
    """SHA-256 (hex) over the relative path and bytes of every ``.py`` and ``.toml`` file."""
    root = _PACKAGE if root is None else Path(root)
    return _digest(root, _sources(root))


def kernel_sources(root: str | Path | None = None) -> list[Path]:
    """The modules the compiled kernels can reach (sorted), from the package's compiled
    functions through the names they use (:func:`mfi.kernel_reach.reachable_sources`).

    For the installed package the answer is kept in ``<numba cache>/reach-<path key>.json``
    with the size and modification time of every source file, and read back while none of
    them changed: the analysis of the sources costs about 0.3 s of every command's start.
    Any edit, added or removed file changes the signature and the analysis runs again; a
    cache that cannot be read or written is ignored.
    """
    root = _PACKAGE if root is None else Path(root)
    if root.resolve() != _PACKAGE:
        return reachable_sources(root)
    memo = _requested_numba_dir()[0] / (
        f"reach-{hashlib.sha256(str(root).encode()).hexdigest()[:12]}.json")
    signature = _stat_signature(root)
    try:
        kept = json.loads(memo.read_text())
        if kept["signature"] == signature:
            return [root / p for p in kept["sources"]]
    except (OSError, ValueError, KeyError, TypeError):
        pass
    found = reachable_sources(root)
    try:
        memo.parent.mkdir(parents=True, exist_ok=True)
        tmp = memo.with_name(f"{memo.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"signature": signature, "sources": [
            p.relative_to(root).as_posix() for p in found]}))
        os.replace(tmp, memo)  # whole or not at all, for processes starting together
    except (OSError, ValueError):
        pass
    return found


def _stat_signature(root: Path) -> str:
    """SHA-256 (hex) over the relative path, size and modification time of every source."""
    h = hashlib.sha256()
    for p in _sources(root):
        st = p.stat()
        h.update(f"{p.relative_to(root).as_posix()}\0{st.st_size}\0{st.st_mtime_ns}\0".encode())
    return h.hexdigest()


def kernel_hash(root: str | Path | None = None) -> str:
    """SHA-256 (hex) over :func:`kernel_sources`: what the compiled kernels can depend on."""
    root = _PACKAGE if root is None else Path(root)
    return _digest(root, kernel_sources(root))


@cache
def code_version() -> str:
    """``"<package version>+<12 hex digits of source_hash()>"``."""
    return f"{__version__}+{source_hash()[:12]}"


def usable_dir(path: Path) -> str | None:
    """None if ``path`` is (or can be made) a directory a file can be created in, else why not.

    Writability is tested by creating a file, not by the mode bits, which root ignores.
    """
    for above in (path, *path.parents):  # the nearest part that exists must be a folder
        if above.exists():
            if not above.is_dir():
                return f"{above} is a file, not a directory"
            break
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError as e:
        return e.strerror or type(e).__name__
    return None


def fallback_dir(what: str) -> Path:
    """A per-user folder under the system's temporary directory, for ``what`` (``numba``,
    ``cache``) when the configured one cannot be written."""
    uid = os.getuid() if hasattr(os, "getuid") else "user"  # one folder per user on POSIX
    return Path(tempfile.gettempdir()) / f"mfi-{uid}" / what


def _requested_numba_dir() -> tuple[Path, str]:
    """The numba cache base directory asked for, and how (the variable or the default)."""
    env = os.environ.get("MFI_NUMBA_CACHE_DIR")
    if env:
        return Path(env), f"MFI_NUMBA_CACHE_DIR={env}"
    return Path.home() / ".cache" / "mfi" / "numba", "the default ~/.cache/mfi/numba"


def numba_cache_dir() -> Path:
    """Where numba caches the compiled kernels of this exact source tree: the directory
    :func:`configure_numba_cache` chose, or, before it ran, the one asked for."""
    if _configured is not None:
        return _configured
    return _requested_numba_dir()[0] / kernel_hash()[:12]


def configure_numba_cache() -> Path:
    """Point numba's cache at :func:`numba_cache_dir` (before any kernel is decorated); once.

    Sets ``NUMBA_CACHE_DIR`` (and numba's loaded configuration) and returns the directory; a
    second call returns the first one's.  An unusable directory is replaced by
    :func:`fallback_dir` with a one-line warning on stderr.  :mod:`mfi.jit` calls it.
    """
    global _configured
    if _configured is not None:
        return _configured
    base, how = _requested_numba_dir()
    d = base / kernel_hash()[:12]
    why = usable_dir(d)
    if why is not None:
        fallback = fallback_dir("numba") / d.name
        where = (f"caching them in {fallback} instead" if usable_dir(fallback) is None else
                 "no temporary folder is writable either")
        sys.stderr.write(f"mfi: warning: {how} cannot hold the compiled kernels ({why}); "
                         f"{where} (set MFI_NUMBA_CACHE_DIR to a writable directory)\n")
        d = fallback
    _configured = d
    os.environ["NUMBA_CACHE_DIR"] = str(d)  # numba re-reads its environment on reload
    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.CACHE_DIR = str(d)
    return d


def kernels_cold() -> bool:
    """True if no compiled kernel of this source tree is cached yet (the first run).

    Configures the cache (:func:`configure_numba_cache`) if no kernel module did yet: the
    caller is about to run kernels.
    """
    d = configure_numba_cache()
    return not (d.is_dir() and any(d.rglob("*.nbi")))
