"""The packages' C kernels: compiled at first use with the system C compiler, loaded with ctypes.

One pattern for every kernel (``identification/_lti_kernel.c``,
``monitoring/_stream_kernel.c``): :func:`load_kernel` compiles a C source
into a per-user cache (once per source text), loads the library and declares
the signatures of the functions the caller names.  Whatever stops that — no
compiler, a failing compile, a library that will not load, a missing symbol,
``ENGINEBENCH_NO_CKERNEL`` set — raises :class:`KernelUnavailableError`
carrying the reason (the compiler's own message included), never a bare
``Exception`` and never a module-level "reason" variable.  The outcome is
remembered per source file, so a missing compiler costs one attempt per
process.

The caller decides what an unavailable kernel means: the LTI filter falls back
to :func:`scipy.signal.lfilter` (the same numbers to rounding, slower); the
streaming monitor falls back to its Python engine under ``engine='auto'`` and
raises under ``engine='c'``.

Environment: ``CC`` (compiler, default ``gcc``), ``ENGINEBENCH_CACHE`` (the
cache directory, default ``$XDG_CACHE_HOME/enginebench`` or
``~/.cache/enginebench``), ``ENGINEBENCH_NO_CKERNEL`` (any non-empty value:
use no kernel).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import tempfile
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["KernelUnavailableError", "load_kernel"]

#: ``restype, argtypes`` of one C function, as ctypes wants them.
Signature = tuple[Any, Sequence[Any]]

_loaded: dict[Path, ctypes.CDLL | str] = {}  # source -> library, or why it is unavailable
_lock = threading.Lock()


class KernelUnavailableError(ImportError):
    """A C kernel cannot be built or loaded; the message says why.

    An :class:`ImportError`, as for any optional compiled accelerator: callers
    that have a slower route catch it and take that route.
    """


def load_kernel(src: str | os.PathLike, functions: Mapping[str, Signature]) -> ctypes.CDLL:
    """Compile ``src`` into the per-user cache (once), load it and declare ``functions``.

    Parameters
    ----------
    src : path-like
        The C source.  The library is named after its stem (leading
        underscores dropped) and a hash of its text, so an edited source is
        recompiled; it is written to a temporary name and renamed, so
        concurrent first uses never load a half-written file.
    functions : mapping of str to (restype, argtypes)
        The functions the caller will call, with their ctypes signatures.

    Returns
    -------
    ctypes.CDLL
        The library, its ``functions`` declared.

    Raises
    ------
    KernelUnavailableError
        No compiler, the compile failed, the library does not load or lacks one
        of ``functions``, or ``ENGINEBENCH_NO_CKERNEL`` is set.  Remembered:
        later calls for the same source raise again without retrying.
    """
    path = Path(os.path.abspath(src))
    with _lock:
        lib = _loaded.get(path)
        if lib is None:
            lib = _loaded[path] = _build(path)
    if isinstance(lib, str):
        raise KernelUnavailableError(f"C kernel {path.name} unavailable: {lib}")
    try:
        for name, (restype, argtypes) in functions.items():
            fn = getattr(lib, name)
            fn.restype = restype
            fn.argtypes = list(argtypes)
    except AttributeError as exc:
        raise KernelUnavailableError(f"C kernel {path.name} unavailable: {exc}") from None
    return lib


def _build(src: Path) -> ctypes.CDLL | str:
    """The loaded library, or the reason it is unavailable."""
    if os.environ.get("ENGINEBENCH_NO_CKERNEL"):
        return "disabled by ENGINEBENCH_NO_CKERNEL"
    try:
        text = src.read_bytes()
        digest = hashlib.sha256(text).hexdigest()[:16]
        cache = _cache_dir()
        cache.mkdir(parents=True, exist_ok=True)
        lib = cache / f"{src.stem.lstrip('_')}-{digest}.so"
        if not lib.exists():
            _compile(src, lib)
        return ctypes.CDLL(str(lib))
    except subprocess.CalledProcessError as exc:
        lines = (exc.stderr or b"").decode(errors="replace").strip().splitlines()
        first = next((ln for ln in lines if "error" in ln), lines[0] if lines else "")
        return f"{exc.cmd[0]} failed with status {exc.returncode}" + (f": {first}" if first else "")
    except (OSError, subprocess.SubprocessError) as exc:
        return f"{type(exc).__name__}: {exc}"


def _compile(src: Path, lib: Path) -> None:
    cc = os.environ.get("CC", "gcc")
    fd, tmp = tempfile.mkstemp(prefix=f".{lib.stem}.", suffix=".so", dir=lib.parent)
    os.close(fd)
    try:
        subprocess.run([cc, "-O3", "-shared", "-fPIC", "-o", tmp, str(src), "-lm"],
                       check=True, capture_output=True, timeout=120)
        os.replace(tmp, lib)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _cache_dir() -> Path:
    base = os.environ.get("ENGINEBENCH_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "enginebench")
    return Path(base)
