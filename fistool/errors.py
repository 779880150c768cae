"""One exception hierarchy for fistool.

Every error a user can cause is a :class:`FistoolError`; its message names the input, what is wrong
and the fix. Only :mod:`fistool.cli` turns it into a one-line message and exit code 2.
"""

from __future__ import annotations


class FistoolError(Exception):
    """Root of every error fistool raises on purpose.

    Its text is always one line: control characters from user input (a newline in a
    ``--set`` value or a file name) are shown escaped (``\\n``).
    """

    def __str__(self) -> str:
        return one_line(super().__str__())


def one_line(text: str) -> str:
    """``text`` with every control character escaped, so it prints as one line."""
    if text.isprintable():
        return text
    return "".join(
        c if c.isprintable() or c == " " else c.encode("unicode_escape").decode() for c in text
    )


class RobotModelError(FistoolError):
    """A robot cannot be loaded or used: bad path, bad URDF, no feet, missing limits, unreachable pose."""

    def __init__(self, source: str, reason: str) -> None:
        self.source = source
        self.reason = reason
        super().__init__(f"{source}: {reason}")


class PolytopeError(FistoolError):
    """A polytope computation gave an inconsistent result (e.g. a vertex violating its H-rep)."""


class ParameterError(FistoolError):
    """A parameter is out of its valid range (e.g. mu <= 0, nodes < 2)."""

    def __init__(self, name: str, value: object, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f"{name} = {value!r} is invalid: expected {expected}")


class TableFileError(FistoolError):
    """A table file is unreadable, corrupted, or was made for another robot or other parameters."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")


class ScenarioError(FistoolError):
    """A scenario file is missing, malformed, or names an unknown key or a value of the wrong type."""

    def __init__(self, file: str, key: str, expected: str) -> None:
        self.file = file
        self.key = key
        self.expected = expected
        where = f"{file}: {key}" if key else file
        super().__init__(f"{where}: {expected}")


class SimulationError(FistoolError):
    """The simulator cannot be built or run for this robot (e.g. MuJoCo rejects the model)."""


class LogFormatError(FistoolError):
    """A file is not an MCAP log, or not one fistool wrote, or cannot be written."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")


class UnfinishedLogWarning(UserWarning):
    """A log ends without MCAP's footer (a killed run): everything up to its last flush is read."""


class DamagedLogWarning(UserWarning):
    """Part of a log failed its CRC or framing checks: that part is skipped, the rest is read."""


class OutputFileError(FistoolError):
    """An output path cannot take a file (a folder, a device, a pipe)."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")
