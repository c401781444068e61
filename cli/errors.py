"""The command's exit codes and the error that carries one (cli/__init__.py lists what
each code means)."""

from __future__ import annotations

EXIT_OK, EXIT_BAKE_FAILED, EXIT_USAGE = 0, 1, 2
EXIT_INTERRUPTED, EXIT_TERMINATED = 128 + 2, 128 + 15
"""Cancelled by SIGINT (Ctrl-C) or SIGTERM: 128 + the signal's number, as shells report a
process that a signal ended."""


class CommandError(Exception):
    """A failure the command reports in one line, with its exit code."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.code = code


def exit_code(error) -> int:
    """EXIT_USAGE for a BakeInputError (the input must change), else EXIT_BAKE_FAILED."""
    from ..bake.core.errors import BakeInputError

    return EXIT_USAGE if isinstance(error, BakeInputError) else EXIT_BAKE_FAILED
