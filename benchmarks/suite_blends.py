"""Save the accuracy suite's scenes as .blend files, for the evaluate command.

Run: .venv/bin/python benchmarks/suite_blends.py [--out out/suite] [cornell interior ...]
then e.g. .venv/bin/python -m indirect_spotlights evaluate out/suite/cornell.blend \\
       --json out/suite/cornell.json --images out/suite/cornell
"""

from __future__ import annotations

import argparse
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from accuracy_sweep import ROOT, build  # noqa: E402


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenes", nargs="*", default=["cornell", "interior", "outdoor", "samurai"])
    parser.add_argument("--out", default=os.path.join(ROOT, "out", "suite"))
    args = parser.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    for name in args.scenes:
        build(name)
        path = os.path.join(args.out, f"{name}.blend")
        bpy.ops.wm.save_as_mainfile(filepath=path)
        print(f"suite: wrote {path}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
