"""Validation and batching of array arguments at the public boundary, shared by every layer,
and the switch between the numpy path and the compiled kernels (``fast=``)."""

import importlib.util
import weakref

import numpy as np

from backhoe.errors import InputError, short_repr
from backhoe.model.machine import Machine

# the largest magnitude of a joint quantity (rad, rad/s, rad/s^2, N m) taken: with the machine
# files' bounds (1e10 kg m^2, 100 m) no product of the dynamics can overflow below it
MAX_MAGNITUDE = 1e12

#: numba is installed (extra 'fast'): the compiled kernels can run
HAS_NUMBA = importlib.util.find_spec("numba") is not None
_FLOAT = np.dtype(float)

# fast=None: the compiled kernels cost a numba import and a cache load (0.5-2 s in a fresh
# process; a first compile on an empty cache ~10 s) that a one-shot call (a CLI command, a
# test) never earns back. The numpy path runs until this process has spent about that long on
# it, estimated per call (one account shared by every function with fast=); then, or once some
# compiled kernels are loaded anyway, the compiled path runs.
AUTO_SECONDS = 0.5  # s of numpy work before fast=None switches to the compiled kernels
_numpy_seconds = 0.0
_compiled_loaded = False


def compiled_loaded() -> None:
    """Record that compiled kernels were loaded in this process (fast=None then uses them)."""
    global _compiled_loaded
    _compiled_loaded = True


FAST_DOC = """fast : bool or None
        Compiled kernels (numba, ``pip install backhoe[fast]``; the same numbers as the numpy
        path, to ~1e-12). None uses them when numba is installed, the call's options have a
        kernel, and the process has either loaded compiled kernels already or spent about
        ``backhoe.batching.AUTO_SECONDS`` on numpy paths (a loop of calls, one huge batch), so
        a one-off call never pays their load; True requires them (an InputError without numba
        or a kernel), False takes the numpy path."""


def documents_fast(fn):
    """Put :data:`FAST_DOC`, the one description of the ``fast`` keyword, where `fn`'s
    docstring says ``{fast}``."""
    fn.__doc__ = fn.__doc__.replace("{fast}", FAST_DOC)
    return fn


def batch_rows(q) -> int:
    """N of a (N, n) batch, else 0 (also for input numpy cannot shape, such as a ragged list:
    validation reports it)."""
    try:
        shape = np.shape(q)
    except ValueError:
        return 0
    return shape[0] if len(shape) == 2 else 0


def use_fast(fast, q, call_s: float, state_s: float, unsupported: str | None = None) -> bool:
    """Whether the compiled kernels run, for `fast` None (auto), True or False.

    `call_s` and `state_s` [s] estimate the numpy path's cost per call and per state of `q`
    (n,) or (N, n); `unsupported` says why the call's options have no compiled kernel (then
    fast=None takes the numpy path and fast=True raises it as an InputError)."""
    global _numpy_seconds
    if fast is None:
        if _compiled_loaded and HAS_NUMBA and unsupported is None:  # a loop's hot path first
            return True
        if not HAS_NUMBA or unsupported is not None:
            return False
        _numpy_seconds += call_s + state_s * max(batch_rows(q), 1)
        return _numpy_seconds > AUTO_SECONDS
    if fast is False:
        return False
    if fast is not True:
        raise InputError(f"`fast` must be True, False or None; got {short_repr(fast)}")
    if not HAS_NUMBA:
        raise InputError("`fast=True` needs numba (pip install backhoe[fast]); it is not installed")
    if unsupported is not None:
        raise InputError(unsupported)
    return True


def lean_rows(n: int, arrays) -> bool:
    """Whether the arrays can go to compiled kernels as they are: float arrays of one shape (n,),
    or C-contiguous of one shape (N, n), N >= 1 (the kernels then check finiteness and magnitude
    themselves; anything else is validated in full)."""
    first = arrays[0]
    if type(first) is not np.ndarray:
        return False
    shape = first.shape
    if len(shape) not in (1, 2) or shape[-1] != n or shape[0] == 0:
        return False
    for a in arrays:
        if type(a) is not np.ndarray or a.dtype is not _FLOAT or a.shape != shape:
            return False
        if len(shape) == 2 and not a.flags.c_contiguous:
            return False
    return True


def as_batch(name: str, value, n: int) -> tuple[np.ndarray, bool]:
    """Return `value` as a float array of shape (N, n), N >= 1, and whether it was a single
    (n,) vector.

    Raises InputError when `value` is None, a boolean, complex, not numeric, not of shape (n,)
    or (N, n), empty, or has a value that is NaN, infinite or beyond +-MAX_MAGNITUDE.
    """
    arr = _real_array(name, value, n)
    if arr.ndim == 1 and arr.shape[0] == n:
        single = True
        arr = arr[None, :]
    elif arr.ndim == 2 and arr.shape[1] == n:
        single = False
    else:
        raise InputError(f"`{name}` must have shape ({n},) or (N, {n}); got {arr.shape}")
    if arr.shape[0] == 0:
        raise InputError(f"`{name}` must not be empty: shape (N, {n}) with N >= 1; got {arr.shape}")
    bad = ~np.isfinite(arr) | (np.abs(arr) > MAX_MAGNITUDE)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        v = arr[row, col]
        at = f" at index {col}" if single else f" at index ({row}, {col})"
        if np.isfinite(v):
            raise InputError(f"`{name}` must be within +-{MAX_MAGNITUDE:g}; got {v}{at}")
        raise InputError(f"`{name}` must be finite; got {v}{at}")
    return arr, single


def _real_array(name: str, value, n: int) -> np.ndarray:
    """`value` as a float ndarray; InputError for None, booleans, complex, strings, objects."""
    expected = f"`{name}` must be real numbers with shape ({n},) or (N, {n})"
    if value is None or isinstance(value, (str, bytes)):
        raise InputError(f"{expected}; got {short_repr(value)}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{expected}; got {short_repr(value)}") from None
    if raw.dtype.kind not in "iuf":
        kinds = {"b": "booleans", "c": "complex numbers", "O": "objects or ragged rows"}
        got = kinds.get(raw.dtype.kind, f"dtype {raw.dtype}")
        raise InputError(f"{expected}; got {got}: {short_repr(value)}")
    return raw.astype(float)


def same_length(**batches: np.ndarray) -> int:
    """Check that the (N, n) batches share N (a single row broadcasts); return N."""
    lengths = {k: v.shape[0] for k, v in batches.items()}
    big = {k: m for k, m in lengths.items() if m != 1}
    if len(set(big.values())) > 1:
        raise InputError(
            "batched arguments must have the same number of rows N; got "
            + ", ".join(f"`{k}` N={m}" for k, m in lengths.items())
        )
    return max(lengths.values())


def broadcast_rows(arr: np.ndarray, N: int) -> np.ndarray:
    """Repeat a single-row (1, n) batch to (N, n); leave (N, n) as it is."""
    return np.broadcast_to(arr, (N, arr.shape[1])) if arr.shape[0] != N else arr


def check_machine(machine) -> None:
    if not isinstance(machine, Machine):
        raise InputError(
            f"`machine` must be a backhoe Machine (see backhoe.load_machine); got {type(machine).__name__}"
        )


def joint_batches(machine, **arrays):
    """Validate and broadcast the named (n,) / (N, n) arrays (None is an error, as any
    non-numeric value: callers replace an omitted optional array before)."""
    check_machine(machine)
    out, single = {}, True
    for name, value in arrays.items():
        arr, s = as_batch(name, value, machine.n)
        out[name] = arr
        single = single and s
    N = same_length(**out)
    for k, v in out.items():
        out[k] = np.ascontiguousarray(broadcast_rows(v, N))
    return out, single, N


class PerMachine:
    """Values computed once per machine (machines are immutable), held weakly; the last
    machine and its value are also held strongly and returned first (a caller's loop skips the
    weak-dictionary lookup).
    ``make(machine)`` runs after :func:`check_machine` on a machine's first call."""

    def __init__(self, make):
        self._make = make
        self._last: tuple = (None, None)
        self._values: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def __call__(self, machine):
        last, value = self._last
        if machine is last:
            return value
        value = self._values.get(machine) if type(machine) is Machine else None
        if value is None:
            check_machine(machine)
            value = self._values[machine] = self._make(machine)
        self._last = (machine, value)
        return value
