"""Validation and batching of array arguments at the public boundary, shared by every layer."""

import numpy as np

from backhoe.errors import InputError
from backhoe.model.machine import Machine


def as_batch(name: str, value, n: int) -> tuple[np.ndarray, bool]:
    """Return `value` as a float array of shape (N, n) and whether it was a single (n,) vector.

    Raises InputError when the shape is not (n,) or (N, n) or a value is NaN or infinite.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(
            f"`{name}` must be numeric with shape ({n},) or (N, {n}); got {value!r}"
        ) from None
    if arr.ndim == 1 and arr.shape[0] == n:
        single = True
        arr = arr[None, :]
    elif arr.ndim == 2 and arr.shape[1] == n:
        single = False
    else:
        raise InputError(f"`{name}` must have shape ({n},) or (N, {n}); got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)][0]
        raise InputError(f"`{name}` must be finite; got {bad}")
    return arr, single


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
    """Validate and broadcast the named (n,) / (N, n) arrays; None passes through."""
    check_machine(machine)
    out, single = {}, True
    for name, value in arrays.items():
        if value is None:
            out[name] = None
            continue
        arr, s = as_batch(name, value, machine.n)
        out[name] = arr
        single = single and s
    present = {k: v for k, v in out.items() if v is not None}
    N = same_length(**present)
    for k, v in present.items():
        out[k] = np.ascontiguousarray(broadcast_rows(v, N))
    return out, single, N
