"""The regression check of the level suite (issue #32): no method may get worse on any level.

The recorded table, docs/levels-recorded.json, holds every (scene, method, RSM resolution)
row of benchmarks/level_suite.py that a change was last judged on: its error (relative L1
over 4x4 blocks, a fraction), its energy (the lights' light over the truth's) and the truth's
own noise. This script compares a new run's results.json with it and fails (exit 1) when a
row's error rose by more than ALLOWED_RISE (2 points) above the recorded one; a row whose
energy moved further from 1 than the recorded one by more than ALLOWED_ENERGY is warned of
(ENERGY lines), not failed. A row the table does not hold is listed as new and fails nothing; `--record` writes the run's rows into the table
(replacing the rows of the same scene, method and resolution), after a change was judged
better on all of them together.

Run, before keeping any change to clustering, shadows or reach (the suite's figures at the
recorded table's own sizes, about 40 minutes on 2 cores):
    .venv/bin/python benchmarks/level_suite.py --resolution 256 --size 96 --samples 4096 \
        --light-samples 256 --dark-light-samples 1024 --methods thesis,spots,area,spots-on,area-on
    .venv/bin/python benchmarks/level_regression.py out/levels/results.json
Exit codes: 0 no regression, 1 a regression, 2 bad input (a missing or unreadable file).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RECORDED = os.path.join(ROOT, "docs", "levels-recorded.json")
ALLOWED_RISE = 0.02
"""The most a row's error (a fraction) may rise above the recorded one: 2 points."""
ALLOWED_ENERGY = 0.03
"""A row's energy moving further from 1 than the recorded energy by more than this (3%) is
warned of."""


def _key(row: dict) -> tuple:
    return row["scene"], row["method"], int(row["resolution"])


def regressions(recorded: list[dict], measured: list[dict],
                allowed_rise: float = ALLOWED_RISE,
                allowed_energy: float = ALLOWED_ENERGY) -> tuple[list[str], list[str], list[str]]:
    """(regressions, energy warnings, new rows), each a list of one-line descriptions. A
    measured row is a regression when its error is above the recorded row's by more than
    allowed_rise; a warning when its energy is further from 1 than the recorded one by more
    than allowed_energy."""
    table = {_key(row): row for row in recorded}
    worse, drifted, new = [], [], []
    for row in measured:
        before = table.get(_key(row))
        name = f"{row['scene']} {row['method']} RSM {row['resolution']}"
        if before is None:
            new.append(f"{name}: error {row['error']:.1%}, energy {row['energy']:.3f} (new)")
            continue
        rise = row["error"] - before["error"]
        drift = abs(row["energy"] - 1.0) - abs(before["energy"] - 1.0)
        if rise > allowed_rise:
            worse.append(f"{name}: error {before['error']:.1%} -> {row['error']:.1%} "
                         f"(+{rise * 100:.1f} points, allowed {allowed_rise * 100:.0f})")
        if drift > allowed_energy:
            drifted.append(f"{name}: energy {before['energy']:.3f} -> {row['energy']:.3f} "
                           f"(error {before['error']:.1%} -> {row['error']:.1%})")
    return worse, drifted, new


def recorded_with(recorded: list[dict], measured: list[dict]) -> list[dict]:
    """The recorded rows with the measured ones in place of those of the same key."""
    table = {_key(row): row for row in recorded}
    for row in measured:
        table[_key(row)] = {name: row[name] for name in (
            "scene", "method", "resolution", "error", "energy", "truth_noise", "lights",
            "texels", "blind_area_share") if name in row}
    return sorted(table.values(), key=_key)


def markdown(recorded: list[dict], measured: list[dict]) -> str:
    """A markdown table of each measured row beside the recorded one of the same key."""
    table = {_key(row): row for row in recorded}
    lines = ["| scene | method | RSM | recorded error / energy | now error / energy | "
             "change | lights now | blind now |", "|---|---|---|---|---|---|---|---|"]
    for row in measured:
        before = table.get(_key(row))
        was = (f"{before['error']:.1%} / {before['energy']:.3f}" if before else "-")
        change = (f"{(row['error'] - before['error']) * 100:+.1f}" if before else "new")
        lines.append(f"| {row['scene']} | {row['method']} | {row['resolution']} | {was} | "
                     f"{row['error']:.1%} / {row['energy']:.3f} | {change} | "
                     f"{row.get('lights', '-')} | {row.get('blind_area_share', 0.0):.1%} |")
    return "\n".join(lines) + "\n"


def _load(path: str) -> dict:
    try:
        with open(path, encoding="utf-8") as stream:
            return json.load(stream)
    except (OSError, ValueError) as error:
        raise SystemExit(_fail(f"cannot read {path}: {error}"))


def _fail(message: str) -> int:
    print(f"level_regression: {message}", file=sys.stderr)
    return 2


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", help="a level_suite.py results.json")
    parser.add_argument("--recorded", default=RECORDED, help="the recorded table (JSON)")
    parser.add_argument("--record", action="store_true",
                        help="write the results' rows into the recorded table")
    parser.add_argument("--markdown", action="store_true",
                        help="also print the rows beside the recorded ones as a markdown table")
    args = parser.parse_args(argv)
    results = _load(args.results)
    measured = results.get("rows", [])
    recorded = (_load(args.recorded) if os.path.exists(args.recorded) or not args.record
                else {"rows": []})
    if args.record:
        rows = recorded_with(recorded.get("rows", []), measured)
        with open(args.recorded, "w", encoding="utf-8") as stream:
            json.dump({"command": results.get("command", ""),
                       "blender_version": results.get("blender_version", ""), "rows": rows},
                      stream, indent=1)
            stream.write("\n")
        print(f"recorded {len(measured)} rows; the table holds {len(rows)}")
        return 0
    worse, drifted, new = regressions(recorded.get("rows", []), measured)
    if args.markdown:
        print(markdown(recorded.get("rows", []), measured))
    for line in new:
        print(line)
    for line in drifted:
        print(f"ENERGY {line}")
    for line in worse:
        print(f"REGRESSION {line}")
    print(f"{len(measured) - len(new)} rows compared, {len(worse)} regressions, "
          f"{len(drifted)} energy warnings, {len(new)} new")
    return 1 if worse else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
