"""Exceptions raised by backhoe.

Every error that bad input can cause is a :class:`BackhoeError`, which subclasses
:class:`ValueError`, and carries a one-line message naming the field, the value and
what was expected.
"""

__all__ = ["BackhoeError", "MachineFileError", "InputError", "one_line", "short_repr", "short_path"]


class BackhoeError(ValueError):
    """Base class of backhoe's errors: bad input, stated in one line."""


class MachineFileError(BackhoeError):
    """A machine file is missing, malformed or physically invalid."""


class InputError(BackhoeError):
    """An argument to a backhoe function has the wrong shape, type or value."""


_REPR_LIMIT = 60


def one_line(text: str, limit: int = _REPR_LIMIT) -> str:
    """`text` with newlines and control characters escaped, cut in the middle to `limit`."""
    text = str(text).encode("unicode_escape", "backslashreplace").decode("ascii")
    if len(text) > limit:
        half = (limit - 3) // 2
        text = f"{text[:half]}...{text[-half:]}"
    return text


def short_repr(value, limit: int = _REPR_LIMIT) -> str:
    """A one-line repr of `value` for messages, at most `limit` characters.

    Arrays are shown as lists and long reprs are cut in the middle (``'abc...xyz'``), so that a
    message never echoes a whole file, a multi-line numpy array or a control character.
    """
    try:
        text = repr(value.tolist()) if hasattr(value, "tolist") else repr(value)
    except Exception:  # a hostile __repr__ must not turn a clean error into a traceback
        text = f"<{type(value).__name__}>"
    return one_line(text, limit)


def short_path(path, limit: int = _REPR_LIMIT) -> str:
    """A path for messages: one line, shortened in the middle (unquoted)."""
    return one_line(path, limit)


# the first word of pydantic's names for union members and validators, which are not file fields
_PYDANTIC_TAGS = {"constrained", "function", "json", "tagged", "literal", "union"}


def validation_message(err, source: str) -> str:
    """One line from a pydantic ValidationError: the field's path, the value, what was expected.

    Paths read like the file: ``links[0].mass``; pydantic's internal names for the members of a
    union (``constrained-float``, ``list[...]``) are left out.
    """
    e = err.errors()[0]
    loc = ""
    for part in e["loc"]:
        if isinstance(part, str) and ("[" in part or part.split("-")[0] in _PYDANTIC_TAGS):
            continue
        loc += f"[{part}]" if isinstance(part, int) else (f".{part}" if loc else str(part))
    if e["type"] == "missing":
        return f"{source}: `{one_line(loc, 120)}` is missing; it must be given"
    if e["type"] == "extra_forbidden":
        return f"{source}: `{one_line(loc, 120)}` is not a known field"
    msg = e["msg"].removeprefix("Value error, ")
    if not loc:  # a check across fields: the message names them; the input is the whole file
        return f"{source}: {one_line(msg, 200)}"
    return f"{source}: `{one_line(loc, 120)}` = {short_repr(e.get('input'))}: {one_line(msg, 200)}"
