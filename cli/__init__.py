"""The headless command.

Two entry points, one function (run):
  blender -b level.blend -c indirect_spotlights bake --output baked.blend [options]
  python -m indirect_spotlights bake level.blend --output baked.blend [options]
  ... evaluate [level.blend] --json report.json --images DIR [options]   (saves nothing)
The bake starts from the scene's stored settings (what the N-panel's Bake button bakes
with, IndirectSpotlightsSettings.to_bake_settings) and changes only the options given.
Errors print one line on stderr (no traceback) and return a non-zero exit code; no output
file is written or changed. The exit codes:
  0    baked, and the output (and the --json report) written
  1    the bake failed: a step of it did not finish (a render, memory), its report holds
       a figure that is not finite, or the report or the output could not be written
  2    the input cannot be baked as given (a BakeInputError, or a bad command line): an
       unknown option or a bad value, a setting out of range (given or stored), no input or
       no output given, an input that is missing, a folder or no .blend, an unknown --scene,
       --sun naming no sun lamp, no sun that renders, a sun below the horizon or of
       negative strength, nothing lit, lights whose power would not be finite (a huge
       --intensity or sun strength); evaluate: no scene camera; an output or report path
       that cannot be written, that is a folder, a symbolic link or no regular file, that
       is the input file (--output without --in-place, --json) or that --json and
       --output share
       --sun-sweep: STEPS not a whole number 1..10,000, START or END not finite, no sun
       lamp to turn or several and no --sun; a step that fails fails the command with that
       step's code, and nothing is written
  130  cancelled by SIGINT (Ctrl-C); 143: by SIGTERM (128 + the signal's number). The bake
       stops at its next step (or the command before it writes), and nothing is written
Outputs: the .blend and the report are each written to a hidden temporary file beside
their target (.NAME.XXXXXXXX.tmp) and renamed over it (os.replace), so that the target is
at every moment either the old file or the whole new one (a SIGKILL may leave the
temporary file); --in-place replaces the file a symbolic link to the input points to, and
keeps the link. No .blend1 backup is made, whatever Blender's Save Versions preference
says: the replace is atomic, and old versions belong in version control. `--json -`
prints the report as one JSON line on stdout; while the command runs, everything else
written to stdout (Blender's "Read blend", "Info: Saved") goes to stderr instead. The
blender executable itself prints its banner before and "Blender quit" after the command.
--sun-sweep START END STEPS bakes once per step (cli/sweep.py: frames of an animated sun, or
degrees of its heading), each a re-bake of the step before; the output holds the last
step's bake and the report adds "sweep", one row per step (its lights, flux and seconds).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import shutil
import signal
import sys
import threading

from .errors import (EXIT_BAKE_FAILED, EXIT_INTERRUPTED, EXIT_OK, EXIT_TERMINATED,  # noqa: F401
                     EXIT_USAGE, CommandError, exit_code)
from .files import (first_line, not_a_library, not_the_input, open_blend, same_file,
                    temporary_beside, writable_file)



class UsageError(Exception):
    """A bad command line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse would print usage and exit; we report one line
        raise UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="indirect_spotlights",
                     description="Bake the sun's first diffuse bounce into spot lights.")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    bake = commands.add_parser("bake", help="bake a .blend file")
    bake.add_argument("input", nargs="?", help="the .blend to bake (default: the open file)")
    target = bake.add_mutually_exclusive_group()
    target.add_argument("--output", help="write the baked .blend here")
    target.add_argument("--in-place", action="store_true", help="save over the input file")
    bake.add_argument("--json", help="write the bake report (JSON) here; '-': one JSON line "
                                     "on stdout")
    _add_bake_setting_options(bake)
    bake.add_argument("--scene", default="", help="scene to bake (default: the active one)")
    bake.add_argument("--sun-sweep", nargs=3, type=float, metavar=("START", "END", "STEPS"),
                      help="bake once for each of STEPS values from START to END: frames "
                           "where the sun is animated, else degrees its heading turns; the "
                           "report lists each step's lights, flux and time")
    bake.add_argument("--rebake-all", action="store_true",
                      help="discard hand edits to generated lights and bring back deleted ones")
    bake.add_argument("--quiet", action="store_true", help="print errors only")
    _add_evaluate_parser(commands)
    return parser


_SCENE = "default: the scene's setting"


def _add_bake_setting_options(parser, leave_out: tuple[str, ...] = ()) -> None:
    """One option for each row of the table of settings (setting_table.BAKE), with its
    tooltip as help; None where not given (the scene's stored setting is kept). Choices are
    given in lower case; --lights-for game|render is the light model by its use."""
    from ..bake.core import setting_table

    for entry in setting_table.BAKE:
        if not entry.flag or entry.name in leave_out:
            continue
        if entry is setting_table.LIGHT_MODEL:
            _add_light_model_options(parser, entry)
            continue
        options = {"dest": entry.name, "default": None,
                   "help": _help(f"{entry.tooltip} ({_SCENE})")}
        if entry.choices:
            options["choices"] = tuple(choice.word for choice in entry.choices)
        elif isinstance(entry.default, bool):
            options["action"] = argparse.BooleanOptionalAction
        elif isinstance(entry.default, str):
            options["metavar"] = "OBJECT"
        else:
            options["type"] = type(entry.default)
        parser.add_argument(entry.flag, **options)


def _help(text: str) -> str:
    return text.replace("%", "%%")  # argparse formats help with %


LIGHTS_FOR = {"game": "spot", "render": "area"}
"""--lights-for: where the lights will be used, and the light model that serves it."""


class _LightsFor(argparse.Action):
    """--lights-for game|render: stores the light model it stands for (LIGHTS_FOR)."""

    def __call__(self, parser, namespace, value, option_string=None):
        setattr(namespace, self.dest, LIGHTS_FOR[value])


def _add_light_model_options(parser, entry) -> None:
    """--lights-for game|render, or --light-model spot|area: the same setting."""
    model = parser.add_mutually_exclusive_group()
    model.add_argument("--lights-for", dest=entry.name, choices=tuple(LIGHTS_FOR),
                       action=_LightsFor, default=None,
                       help=_help(f"{entry.tooltip}: game (spot lights: glTF and game "
                                  f"engines) or render (area lights: Blender's renders) "
                                  f"({_SCENE})"))
    model.add_argument(entry.flag, dest=entry.name, default=None,
                       choices=tuple(choice.word for choice in entry.choices),
                       help="the same by the lights' kind: spot (game) or area (render)")


def _add_evaluate_parser(commands) -> None:
    from ..bake.core import setting_table

    evaluate = commands.add_parser(
        "evaluate", help="measure a bake against Cycles' one-bounce ground truth (saves nothing)")
    evaluate.add_argument("input", nargs="?", help="the .blend to evaluate (default: the open file)")
    evaluate.add_argument("--json", help="write every figure (JSON) here")
    evaluate.add_argument("--images", help="write the pictures (PNG) into this folder")
    evaluate.add_argument("--scene", default="", help="scene to evaluate (default: the active one)")
    # The bake evaluated is the one `bake` (and the panel's Evaluate) would make: the
    # scene's settings, changed by the options given; --bounces sets its max bounces.
    _add_bake_setting_options(evaluate, leave_out=("max_bounces",))
    for entry in setting_table.EVALUATE:
        default = "the bake's own" if entry.default is None else entry.default
        evaluate.add_argument(entry.flag, dest=entry.name, type=int, default=entry.default,
                              help=_help(f"{entry.tooltip} (default: {default})"))
    evaluate.add_argument("--no-eevee", action="store_true", help="skip the EEVEE render")
    evaluate.add_argument("--no-light-noise", action="store_true",
                          help="render the Cycles lights once (no noise figure for them)")


def _fail(message: str, code: int) -> int:
    print(f"indirect_spotlights: error: {message}", file=sys.stderr)
    return code


def run(argv: list[str], open_file: bool) -> int:
    """Parse argv and bake. open_file: whether an input .blend must be given and loaded
    (the bpy module) or the open file is baked (inside Blender)."""
    try:
        args = build_parser().parse_args(argv)
    except UsageError as error:
        return _fail(str(error), EXIT_USAGE)
    try:
        if args.command == "evaluate":
            from .evaluate import evaluate_command  # noqa: PLC0415 (needs bpy)
            return evaluate_command(args, open_file)
        return _bake_command(args, open_file)
    except CommandError as error:
        return _fail(str(error), error.code)


def _bake_command(args, open_file: bool) -> int:
    to_stdout = args.json == "-"
    with _Signals() as signals, _stdout_kept_for_the_report(to_stdout) as stdout:
        output = _checked_paths(args, open_file)
        scene = chosen_scene(args)
        settings = bake_settings(args, scene)
        if args.sun_sweep:
            report, steps = _sweep(args, scene, settings, signals)
        else:
            report, steps = _bake(args, scene, settings, signals), None
        signals.check()  # a signal during the emit or the estimate, after the last step
        in_file = _lights_in_file(scene)
        text = _report_text(report, output, in_file, one_line=to_stdout, steps=steps)
        _write(output, None if to_stdout else args.json, text, signals)
        if to_stdout:
            stdout.write(text + "\n")
            stdout.flush()
    if not args.quiet:
        _print_outcome(report, output, in_file)
    _print_warnings(report)
    return EXIT_OK


WARNING_EFFECTS = ("texel size",)
"""Decisions that say a bake is far from usable: printed as warnings, with --quiet too."""


def _print_warnings(report) -> None:
    for decision in report.decisions:
        if decision["effect"] in WARNING_EFFECTS:
            print(f"indirect_spotlights: warning: {decision['why']}", file=sys.stderr)


def _lights_in_file(scene) -> int:
    """The generated lights the baked file holds: the bake's new ones (the report's
    lights), the kept ones and any a bake of one sun left to the other suns."""
    from ..bake.blender import emit

    return len(emit.generated_lights(scene))


class _Signals:
    """While the with block runs (in the main thread), SIGINT and SIGTERM do not end the
    process: they are recorded, and check() then cancels the command. The bake checks at
    each of its steps (the progress callback), the command before it writes. The previous
    handlers come back afterwards; one that Python did not install (inside Blender, its
    own C handler) cannot be put back from Python and becomes the default (Blender exits
    after its -c command anyway)."""

    _CODES = {signal.SIGINT: (EXIT_INTERRUPTED, "SIGINT (Ctrl-C)"),
              signal.SIGTERM: (EXIT_TERMINATED, "SIGTERM")}

    def __init__(self):
        self.received = None
        self._previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for number in self._CODES:
                self._previous[number] = signal.signal(number, self._record)
        return self

    def __exit__(self, *_exception):
        for number, handler in self._previous.items():
            signal.signal(number, signal.SIG_DFL if handler is None else handler)
        self._previous.clear()

    def _record(self, number, _frame) -> None:
        if self.received is None:
            self.received = number

    def check(self) -> None:
        """A CommandError with the signal's exit code, once a signal was received."""
        if self.received is not None:
            code, name = self._CODES[self.received]
            raise CommandError(f"cancelled by {name}: nothing was written", code)


_REPORT_FD: int | None = None
"""The process's own stdout, where `python -m indirect_spotlights` sent everything else to
stderr before bpy started (keep_stdout_for_the_report): `--json -` writes the report there."""


def wants_report_on_stdout(argv: list[str]) -> bool:
    """Whether the command line asks for the report on stdout (`--json -`)."""
    return "--json=-" in argv or any(a == "--json" and b == "-" for a, b in zip(argv, argv[1:]))


def keep_stdout_for_the_report() -> None:
    """From now on file descriptor 1 is stderr, and the process's stdout is kept for the
    report alone: called before bpy is imported, which logs to stdout as it starts on some
    versions (Blender 5.3: its color management's configuration line)."""
    global _REPORT_FD
    sys.stdout.flush()
    _REPORT_FD = os.dup(1)
    os.dup2(2, 1)


@contextlib.contextmanager
def _stdout_kept_for_the_report(active: bool):
    """Yields a stream to the process's stdout. If active, everything else written to
    stdout meanwhile (Blender prints to file descriptor 1) goes to stderr instead, so that
    the report is the only line there."""
    if not active:
        yield sys.stdout
        return
    if _REPORT_FD is not None:  # stdout went to stderr before bpy started
        with open(_REPORT_FD, "w", encoding="utf-8", closefd=False) as stdout:
            yield stdout
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        with open(saved, "w", encoding="utf-8", closefd=False) as stdout:
            yield stdout
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def _print_outcome(report, output: str, in_file: int) -> None:
    for line in report.decision_lines():
        print(f"indirect_spotlights: decided {line}", file=sys.stderr)
    print(f"indirect_spotlights: {report.summary()}; wrote {output} ({in_file} generated "
          "lights in all)", file=sys.stderr)


def _checked_paths(args, open_file: bool) -> str:
    """Open the input, if given, and check where the results go; the output's path."""
    import bpy

    if args.input:
        open_blend(args.input)
    elif open_file:
        raise CommandError("give the .blend file to bake", EXIT_USAGE)
    source = bpy.data.filepath
    if args.in_place and not source:
        raise CommandError("--in-place needs a saved .blend file", EXIT_USAGE)
    # In place: the file itself, where the input is a symbolic link to it.
    output = (os.path.abspath(args.output) if args.output
              else os.path.realpath(source) if args.in_place else "")
    if not output:
        raise CommandError("give --output FILE.blend or --in-place", EXIT_USAGE)
    if not args.in_place:
        not_the_input(output, source, "--output", "give --in-place to bake over the input")
    not_a_library(output, "--output")
    writable_file(output, "--output")
    if args.json and args.json != "-":
        not_the_input(args.json, source, "--json", "name another file for the report")
        if same_file(args.json, output):
            raise CommandError(f"--json {args.json} is the output .blend too: name another "
                                "file for the report", EXIT_USAGE)
        not_a_library(args.json, "--json")
        writable_file(args.json, "--json")
    return output


def chosen_scene(args):
    """The scene named by --scene, or the active one."""
    import bpy

    if not args.scene:
        return bpy.context.scene
    scene = bpy.data.scenes.get(args.scene)
    if scene is None:
        raise CommandError(f"no scene named '{args.scene}'", EXIT_USAGE)
    return scene


def bake_settings(args, scene):
    """The scene's stored settings, as the panel's button bakes them, changed by the options
    given (each option's dest is its setting's name in the table)."""
    from ..bake.core import setting_table
    from ..bake.core.errors import BakeError

    given = {}
    for entry in setting_table.BAKE:
        value = getattr(args, entry.name, None)  # evaluate lacks some of the options
        if value is not None:
            given[entry.name] = (value.upper() if entry.choices and value.upper() in entry.values
                                 else value)
    limits = {name: given.pop(name) for name in list(given)
              if setting_table.setting(name).group == "limits"}
    stored = scene.indirect_spotlights.to_bake_settings()
    try:
        return dataclasses.replace(stored, limits=dataclasses.replace(stored.limits, **limits),
                                   **given).validated()
    except (ValueError, BakeError) as error:
        raise CommandError(str(error), EXIT_USAGE) from error


def _bake(args, scene, settings, signals: _Signals):
    """Bake the scene; the report. The scene keeps the report, and the intensity its lights
    were made with (for later changes of it). A signal cancels the bake at its next step."""
    import bpy

    from ..bake.core.errors import BakeCancelled, BakeError
    from ..bake.blender.pipeline import bake

    printer = None if args.quiet else _progress_printer()

    def progress(stage: str, fraction: float) -> None:
        if signals.received is not None:
            raise BakeCancelled("cancelled")
        if printer is not None:
            printer(stage, fraction)

    view_layer = bpy.context.view_layer if scene == bpy.context.scene else scene.view_layers[0]
    try:
        with bpy.context.temp_override(scene=scene, view_layer=view_layer):
            report = bake(bpy.context, settings, progress, keep_edits=not args.rebake_all)
    except BakeCancelled as error:
        signals.check()
        raise CommandError(str(error), EXIT_BAKE_FAILED) from error
    except BakeError as error:
        raise CommandError(str(error), exit_code(error)) from error
    scene.indirect_spotlights.bounce_intensity = settings.bounce_intensity
    scene.indirect_spotlights.store_report(report)
    return report


def _sweep(args, scene, settings, signals: _Signals):
    """--sun-sweep: one bake per step (cli/sweep.py); (the last report, the steps' rows)."""
    import bpy

    from . import sweep

    try:
        values = sweep.sweep_values(*args.sun_sweep)
        sun = sweep.swept_sun(scene, settings.sun_name)
    except ValueError as error:
        raise CommandError(str(error), EXIT_USAGE) from error

    def bake_once():
        signals.check()
        return _bake(args, scene, settings, signals)

    def printed(text: str) -> None:
        if not args.quiet:
            print(f"indirect_spotlights: {text}", file=sys.stderr)

    override = {} if scene == bpy.context.scene else {"scene": scene,
                                                       "view_layer": scene.view_layers[0]}
    with bpy.context.temp_override(**override):
        return sweep.sweep(scene, sun, values, bake_once, printed)


def _report_text(report, output: str, lights_in_file: int, one_line: bool,
                 steps: list[dict] | None = None) -> str:
    """The report as JSON text (one line, or indented), with the output's path, the
    generated lights it holds and a sweep's steps ("sweep", where there were any); only
    valid JSON: a figure that is not finite fails the command (EXIT_BAKE_FAILED) before
    anything is written."""
    figures = report.as_dict() | {"lights_in_file": lights_in_file, "output": output}
    if steps is not None:
        figures["sweep"] = steps
    try:
        return json.dumps(figures, allow_nan=False, indent=None if one_line else 2)
    except ValueError as error:
        raise CommandError(f"the bake report holds a number that is not finite ({error})",
                            EXIT_BAKE_FAILED) from error


def _write(output: str, report_path: str | None, report_text: str,
           signals: _Signals | None = None) -> None:
    """Write the baked .blend (a copy) to output and the report to report_path (if given):
    each to a temporary file beside its target, then, once both are whole (and no signal
    came meanwhile), renamed over the targets, the .blend first. If anything fails, the
    temporary files go and the targets are as they were."""
    import bpy

    written: list[tuple[str, str]] = []  # (temporary file, target)
    target = report_path or output
    try:
        if report_path:
            written.append((temporary_beside(report_path), report_path))
            with open(written[-1][0], "w", encoding="utf-8") as stream:
                stream.write(report_text)
        target = output
        written.append((temporary_beside(output), output))
        # Blender writes the file itself, and would make a .blend1 of one that exists.
        os.remove(written[-1][0])
        try:
            bpy.ops.wm.save_as_mainfile(filepath=written[-1][0], copy=True)
        except RuntimeError as error:
            raise CommandError(f"cannot save {output}: {first_line(error)}",
                                EXIT_BAKE_FAILED) from error
        if signals is not None:
            signals.check()
        for temporary, target in reversed(written):
            if os.path.isfile(target):
                shutil.copymode(target, temporary)
            os.replace(temporary, target)
        written.clear()
    except OSError as error:
        verb = "save" if target == output else "write"
        raise CommandError(f"cannot {verb} {target}: {error.strerror or error}",
                            EXIT_BAKE_FAILED) from error
    finally:
        for temporary, _ in written:
            for path in (temporary, temporary + "@"):  # and Blender's own temporary file
                if os.path.lexists(path):
                    os.remove(path)


def _progress_printer():
    """A progress line on stderr at each new stage and every further 10% of the bake."""
    last = {"stage": None, "tenth": -1}

    def progress(stage: str, fraction: float) -> None:
        tenth = int(fraction * 10)
        if stage != last["stage"] or tenth > last["tenth"]:
            last["stage"], last["tenth"] = stage, tenth
            print(f"indirect_spotlights: {stage} {fraction:.0%}", file=sys.stderr)
    return progress


def execute_cli(argv: list[str]) -> int:
    """Blender's registered command: `blender -b FILE -c indirect_spotlights ...`."""
    return run(list(argv), open_file=False)


def main(argv: list[str]) -> int:
    """`python -m indirect_spotlights ...` with the bpy module: registers the add-on first."""
    from .. import register
    import bpy
    if not hasattr(bpy.types.Scene, "indirect_spotlights"):
        register()
    return run(argv, open_file=True)
