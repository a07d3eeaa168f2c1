"""Build and load the optional compiled kernels (plain C through ctypes).

Two hot loops have a C twin: the plant step (`plant_native.c`, twin of model.py,
plant.py, disturbance.py and actuator.py) and the DSSMC step (usv_formation's
`dssmc_native.c`, twin of dssmc.py, observer.py, filters.py and lvtd.py).  The
Python modules are the reference: the C does the same IEEE-754 operations in the
same order, with the same libm sin/cos/tanh, so a run gives the same numbers bit
for bit either way (tests/test_native.py checks it).  The C only makes it faster.

The shared library is compiled on first use with the system C compiler into a
cache folder keyed by the source's hash, so a fresh clone needs nothing but `cc`:

    $USV_NATIVE_CACHE, else $XDG_CACHE_HOME/usv_formation, else ~/.cache/usv_formation

`USV_NATIVE` chooses:
    auto (default)  the C kernels if they build, else Python (with one warning)
    0 / off         always Python
    1 / on          the C kernels or an error
Every process of a run reads the same variable, so a ROS run and a headless run
on one machine use the same arithmetic.
"""
from __future__ import annotations

import contextlib
import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

# No -ffast-math, and no contraction of a*b+c into a fused multiply-add: either would
# change the last bits of results relative to the Python reference.
CFLAGS = ["-O2", "-std=c99", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math"]

_loaded: dict[str, ctypes.CDLL | None] = {}


class NativeBuildError(RuntimeError):
    """The C kernel could not be compiled or loaded (message names the source and the cause)."""


def mode() -> str:
    """'auto', 'off' or 'on', from $USV_NATIVE."""
    raw = os.environ.get("USV_NATIVE", "auto").strip().lower()
    if raw in ("", "auto"):
        return "auto"
    if raw in ("0", "off", "false", "no", "python"):
        return "off"
    if raw in ("1", "on", "true", "yes", "c"):
        return "on"
    raise NativeBuildError(f"USV_NATIVE={raw!r}: expected auto, 0/off or 1/on")


def cache_dir() -> Path:
    if os.environ.get("USV_NATIVE_CACHE"):
        return Path(os.environ["USV_NATIVE_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "usv_formation"


def _compile(source: Path) -> Path:
    text = source.read_bytes()
    key = hashlib.sha256(text + " ".join(CFLAGS).encode() + sys.platform.encode()).hexdigest()[:16]
    out = cache_dir() / f"{source.stem}-{key}.so"
    if out.exists():
        return out
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise NativeBuildError(f"{source}: no C compiler (cc or gcc) on PATH; set USV_NATIVE=0 to run in Python")
    out.parent.mkdir(parents=True, exist_ok=True)
    # compile to a private name, then rename: processes starting together never load half a file
    fd, tmp = tempfile.mkstemp(prefix=f".{source.stem}-", suffix=".so", dir=out.parent)
    os.close(fd)
    try:
        res = subprocess.run([cc, *CFLAGS, "-o", tmp, str(source), "-lm"], capture_output=True, text=True)
        if res.returncode != 0:
            raise NativeBuildError(f"{source}: {cc} failed (exit {res.returncode}): {res.stderr.strip()[:2000]}")
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


def load(source: Path, signatures: dict[str, tuple]) -> ctypes.CDLL | None:
    """The compiled library of `source`, or None when USV_NATIVE says Python (or auto and it fails).

    `signatures`: function name -> (restype, [argtypes]), set once when the library loads.
    """
    source = Path(source).resolve()
    key = str(source)
    if key in _loaded:
        return _loaded[key]
    m = mode()
    lib = None
    if m != "off":
        try:
            lib = ctypes.CDLL(str(_compile(source)))
            for name, (restype, argtypes) in signatures.items():
                fn = getattr(lib, name)
                fn.restype, fn.argtypes = restype, argtypes
        except (NativeBuildError, OSError) as exc:
            if m == "on":
                raise NativeBuildError(str(exc)) from None
            warnings.warn(f"compiled kernel unavailable, running the Python reference instead: {exc}",
                          RuntimeWarning, stacklevel=2)
    _loaded[key] = lib
    return lib


def backend_name(lib: ctypes.CDLL | None) -> str:
    return "c" if lib is not None else "python"


def forget() -> None:
    """Drop the loaded libraries, so the next load reads USV_NATIVE again."""
    _loaded.clear()


@contextlib.contextmanager
def forced(setting: str):
    """Run a block with USV_NATIVE=setting ('on', 'off', 'auto'), then restore it."""
    saved = os.environ.get("USV_NATIVE")
    os.environ["USV_NATIVE"] = setting
    forget()
    try:
        yield
    finally:
        if saved is None:
            del os.environ["USV_NATIVE"]
        else:
            os.environ["USV_NATIVE"] = saved
        forget()
