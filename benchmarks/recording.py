"""A stand-in that records the calls of a function it passes through, for benchmarks that
need the arguments a bake gave one of its steps."""

from __future__ import annotations


class Recorder:
    """Calls `function` and keeps each call's (args, kwargs): `last` is the latest's."""

    def __init__(self, function):
        self.function = function
        self.calls: list[tuple[tuple, dict]] = []

    def __call__(self, *args, **kwargs):
        self.calls.append((args, kwargs))
        return self.function(*args, **kwargs)

    @property
    def last(self) -> tuple[tuple, dict]:
        return self.calls[-1]
