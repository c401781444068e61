"""Steps of a long job as generators: each yields the fraction of itself done, 0..1, and
returns its result, so one job can report progress, be cancelled between steps (closing the
generator) and run without a UI alike. NumPy-free, no bpy."""

from __future__ import annotations


def staged(stage: str, steps, start: float, width: float, announce: bool = False):
    """Generator: runs `steps` as (stage, start + width x fraction) of the whole job and
    returns what it returns; announce yields (stage, start) first. Closed early, it closes
    `steps` at once (their clean-up runs now, not when they are collected)."""
    try:
        if announce:
            yield stage, start
        while True:
            try:
                fraction = next(steps)
            except StopIteration as finished:
                return finished.value
            yield stage, start + width * fraction
    finally:
        steps.close()


def scaled(steps, start: float, width: float):
    """Generator: runs `steps`, yielding start + width x each fraction it yields, and returns
    what it returns: one pass of several inside a job's own 0..1 (width 0 holds at start)."""
    try:
        while True:
            try:
                fraction = next(steps)
            except StopIteration as finished:
                return finished.value
            yield start + width * fraction
    finally:
        steps.close()
