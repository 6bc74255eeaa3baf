"""The one error type for bad user input.

Anything the user typed that we refuse (a malformed expression, a negative
gain, e <= 0, NaN, mismatched sizes) raises :class:`InputError`.  The CLI turns
it into a single line ``bcast: error: <message>`` on stderr and exit code 2.
"""


class InputError(ValueError):
    """Bad user input; the message must be one line and name the offending part.

    The command line prints it as ``bcast: error: <message>`` and exits with code 2.

    Parameters
    ----------
    message : str
        What is wrong and with which input; white space is folded into one line.
    """

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split()))


#: Exit codes of the ``bcast`` command (docs/guide/conventions.md, ``bcast --help``).
EXIT_OK = 0
EXIT_INTERNAL_ERROR = 1
EXIT_BAD_INPUT = 2
EXIT_REQUIRED_FAILS = 3
EXIT_REQUIRED_UNKNOWN = 4


def require_finite(name: str, value: float) -> float:
    """Return float(value) or raise InputError when it is NaN or infinite."""
    import math

    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{name} must be finite, got {value!r}")
    return v


def require_positive(name: str, value: float) -> float:
    """Return float(value) or raise InputError unless it is finite and > 0."""
    v = require_finite(name, value)
    if v <= 0:
        raise InputError(f"{name} must be > 0, got {value!r}")
    return v


def require_nonnegative(name: str, value: float) -> float:
    v = require_finite(name, value)
    if v < 0:
        raise InputError(f"{name} must be >= 0, got {value!r}")
    return v


def refuse_unknown_keywords(unknown, takes, who: str, hint: str = "") -> None:
    """InputError for the first name of ``unknown`` (keywords a function does not take), if any.

    The one wording of the refusal everywhere (the facade, ``make_config``, ``make_sweep``):
    ``unknown keyword 'x'; <who> takes <takes>`` and an optional ``hint``.
    """
    names = list(unknown)
    if names:
        raise InputError(f"unknown keyword {names[0]!r}; {who} takes {', '.join(takes)}{hint}")
