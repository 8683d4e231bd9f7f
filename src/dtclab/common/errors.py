"""The error types dtclab raises: bad input, and runs that could not finish for another reason.

Every input-error message names the offending field (as a dotted scenario key where there is one)
and the allowed range, so the command line can print it as one line and exit with code 2.
"""

from __future__ import annotations


class DtclabInputError(ValueError):
    """Bad input: a field outside its allowed range, an unknown key or preset, a wrong type.

    Parameters
    ----------
    key : str
        Dotted name of the offending field, e.g. ``control.torque_band``.
    message : str
        What is wrong and what is allowed, e.g. ``"must be > 0 [N·m], got -1"``.
    """

    def __init__(self, key: str, message: str) -> None:
        self.key = one_line(key)
        self.message = one_line(message)
        super().__init__(f"{self.key}: {self.message}" if self.key else self.message)

    def __reduce__(self):
        # picklable with both arguments, so errors raised in worker processes arrive intact
        return (type(self), (self.key, self.message))


class DtclabRunError(RuntimeError):
    """A run that could not finish although its input is valid (e.g. a sweep's worker process
    was killed); the message is one line and says what was kept."""

    def __init__(self, message: str) -> None:
        self.message = one_line(message)
        super().__init__(self.message)

    def __reduce__(self):
        return (type(self), (self.message,))


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped a command (raised by the handlers of
    :func:`dtclab.common.interrupts.stop_signals_raise`; a ``KeyboardInterrupt``, so every cleanup
    that handles Ctrl-C handles it too).

    Attributes
    ----------
    signum : int
        The signal that arrived.
    written : list of Path
        Result directories that were already published whole when the signal took effect (a
        signal that arrives while a result is being swapped into place waits until it is).
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = int(signum)
        self.written: list = []

    @property
    def exit_code(self) -> int:
        """The shell's convention: 128 + the signal number (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + self.signum


def one_line(text: str) -> str:
    """Escape line breaks and other control characters so an error stays on one line."""
    text = str(text)
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text)
