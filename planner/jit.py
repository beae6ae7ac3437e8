"""The one place that configures numba for the planner's hot loops.

Compiled kernels are cached on disk. numba's cache only notices edits to a kernel's own file, not to
the kernels it calls in other files, so the cache folder is keyed by a hash of the whole package
source: any edit anywhere in ``planner/`` starts a fresh cache instead of loading a stale kernel.
Set ``AUV_STUDIO_NUMBA_CACHE_DIR`` to choose the parent folder (default: the user cache folder).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

import numba
from numba.core import cgutils, types
from numba.extending import intrinsic

__all__ = ["jit", "jit_phase", "jit_parallel", "prange", "borrowed", "claim_next", "kernels_compiled",
           "mark_kernels_compiled", "COMPILE_NOTE"]

_F = TypeVar("_F", bound=Callable[..., Any])


def _source_hash() -> str:
    digest = hashlib.sha256(numba.__version__.encode())
    for path in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _cache_dir() -> Path:
    base = os.environ.get("AUV_STUDIO_NUMBA_CACHE_DIR")
    if base:
        root = Path(base)
    else:
        root = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "auv-studio" / "numba"
    return root / _source_hash()


try:
    _dir = _cache_dir()
    _dir.mkdir(parents=True, exist_ok=True)
    numba.config.CACHE_DIR = str(_dir)  # type: ignore[attr-defined]
    _CACHE = True
except OSError:  # read-only home: compile every time rather than fail
    _CACHE = False

prange = numba.prange

# How long a first run waits for the compiler (all kernels, measured on a 2-core laptop-class VM)
COMPILE_NOTE = ("compiling the simulator's kernels: the first run after an install or upgrade waits "
                "about 1-2 minutes for numba; later runs load them from the cache")
# the closed loop's two kernels: one vehicle runs the serial one, a batch the parallel one
CLOSED_LOOP_KERNELS = ("serial", "parallel")
_marked: set[str] = set()


def kernels_compiled() -> bool:
    """Whether runs in this install load the closed loop's kernels from the cache (else: compile).

    A kernel is marked once a closed-loop batch has run it from this cache folder
    (``mark_kernels_compiled``); without a writable cache every process compiles.
    """
    return _CACHE and all((_dir / f"compiled-{kernel}").exists() for kernel in CLOSED_LOOP_KERNELS)


def mark_kernels_compiled(kernel: str) -> None:
    """Record that closed-loop kernel ``kernel`` (serial/parallel) is in the cache (cheap, idempotent)."""
    if kernel in _marked or not _CACHE:
        return
    try:
        (_dir / f"compiled-{kernel}").touch()
    except OSError:
        return
    _marked.add(kernel)


def jit(func: _F) -> _F:
    """Compile a scalar helper or serial kernel (nopython, cached, IEEE maths: bit-reproducible).

    ``error_model="numpy"``: a float division by zero gives inf/nan as IEEE says instead of a
    Python ``ZeroDivisionError``, so no division in a hot loop carries a zero check (the kernels
    guard their divisors themselves; about 15 % faster, results unchanged).
    """
    return cast(_F, numba.njit(cache=_CACHE, fastmath=False, nogil=True, error_model="numpy")(func))


def jit_phase(func: _F) -> _F:
    """Compile a phase of the closed loop's step, inlined into its caller (numba IR inlining).

    A phase takes the step's state as named tuples of arrays (``planner.state``); numba passes a
    named tuple as all its arrays' fields, a few hundred arguments for the step's scratch, so a
    phase called as a function costs more than it does (a third of the loop's time, measured).
    Inlined, each field access is a local variable again. Called on its own (a test), it compiles as
    any ``jit`` function.
    """
    return cast(_F, numba.njit(cache=_CACHE, fastmath=False, nogil=True, error_model="numpy",
                               inline="always")(func))


def jit_parallel(func: _F) -> _F:
    """Compile a kernel whose outer ``prange`` loop runs over independent vehicles."""
    return cast(_F, numba.njit(cache=_CACHE, fastmath=False, nogil=True, parallel=True,
                                error_model="numpy")(func))


@intrinsic
def borrowed(_typingctx: Any, array: Any) -> Any:
    """``borrowed(a)`` (in compiled code): ``a`` itself, minus its reference count.

    numba counts references per allocation, with an atomic add and subtract on the allocation's
    counter for every array handed to a call. A batch's vehicles are views of shared allocations
    (and share the read-only inputs), so on two threads every call in the step loop made the two
    cores fight over the same few cache lines. A borrowed array carries no owner (a null meminfo,
    which numba's reference counting skips); it must not outlive the array it was made from, so
    borrow only arrays that stay alive for the whole call: the kernel's arguments (the caller holds
    them), or an array the function itself uses again at its end (``closed_loop._hold``).
    """
    if not isinstance(array, types.Array):
        return None

    def codegen(context: Any, builder: Any, _signature: Any, args: Any) -> Any:
        source = context.make_array(array)(context, builder, value=args[0])
        view = context.make_array(array)(context, builder)
        for field in ("data", "shape", "strides", "itemsize", "nitems"):
            setattr(view, field, getattr(source, field))
        view.meminfo = cgutils.get_null_value(view.meminfo.type)
        view.parent = cgutils.get_null_value(view.parent.type)
        return view._getvalue()

    return array(array), codegen


@intrinsic
def claim_next(_typingctx: Any, counter: Any) -> Any:
    """``claim_next(counter)`` (in compiled code): atomically add 1 to ``counter[0]`` (an int64
    array) and return the value before, so threads sharing ``counter`` each get a different number.

    This is how a parallel kernel hands out work one item at a time: numba's OpenMP layer splits a
    ``prange`` into equal blocks up front (``omp for`` with the static schedule, also with
    ``parallel_chunksize``), so a thread whose block finished early waits at the end of the loop
    for the other's. Monotonic ordering suffices: the counter only picks items, which are
    independent and published by the loop's closing barrier.
    """
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64):
        return None

    def codegen(context: Any, builder: Any, _signature: Any, args: Any) -> Any:
        array = context.make_array(counter)(context, builder, value=args[0])
        one = context.get_constant(types.int64, 1)
        return builder.atomic_rmw("add", array.data, one, "monotonic")

    return types.int64(counter), codegen


def _borrowed_python(array: Any) -> Any:
    """The uncompiled ``borrowed``: Python counts references itself, so the array as it is."""
    return array


def _claim_next_python(counter: Any) -> int:
    """The uncompiled ``claim_next``: one thread runs the loop, so a plain read-and-increment."""
    claimed = int(counter[0])
    counter[0] = claimed + 1
    return claimed


if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]
    # NUMBA_DISABLE_JIT=1 runs the kernels as Python (bench/closed_loop.py's baseline, tests of the
    # uncompiled path); an intrinsic has no Python body, so it gets these stand-ins
    borrowed = _borrowed_python  # type: ignore[assignment]  # noqa: F811
    claim_next = _claim_next_python  # type: ignore[assignment]  # noqa: F811
