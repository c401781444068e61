"""What benchmarks/accuracy_sweep.py writes: its rows, the plot, the table, the presets'
figures for the panel and the README's block, each carrying the commit measured and the
command that measured it. No bake here: rows in, files out (matplotlib for the plot)."""

from __future__ import annotations

import csv
import datetime
import json
import os
import shutil
import subprocess
import sys
import textwrap
from dataclasses import dataclass, field

SCENE_LABELS = {"cornell": "Cornell box", "interior": "interior", "outdoor": "outdoor",
                "samurai": "monastery"}
METHOD_LABELS = {"thesis": "thesis (Clustered)", "spots": "adaptive spots (Game Engine)",
                 "area": "adaptive area (Blender Renders)"}
LIGHT_MODELS = {"spots": "SPOT", "area": "AREA"}
LIGHTS_FOR = {"SPOT": "Game Engine", "AREA": "Blender Renders"}
COLOURS = {"thesis": "tab:grey", "spots": "tab:blue", "area": "tab:orange"}
PRESET_ORDER = ("DRAFT", "MEDIUM", "HIGH")

DOCS = {"accuracy_time.png": "docs/images/accuracy_time.png", "curve.md": "docs/curve.md",
        "preset_figures.json": "properties/preset_figures.json"}
"""Where --write-docs copies each written file, relative to the repository root."""
README_BEGIN = "<!-- accuracy_sweep: begin -->"
README_END = "<!-- accuracy_sweep: end -->"


def commit_of(root: str) -> str:
    """HEAD's short hash, with '+changes' where files other than the sweep's own outputs
    differ from it (the figures would then not be that commit's)."""
    head = subprocess.run(["git", "-C", root, "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True, check=True).stdout.strip()
    outputs = [f":(exclude){path}" for path in (*DOCS.values(), "README.md")]
    changed = subprocess.run(["git", "-C", root, "status", "--porcelain", "--", ".", *outputs],
                             capture_output=True, text=True, check=True).stdout.strip()
    return head + ("+changes" if changed else "")


@dataclass
class Run:
    """One sweep: what it ran (command, settings), where (commit, Blender, cores, date) and
    its rows (accuracy_sweep.row_of)."""

    command: str
    commit: str
    settings: dict
    blender: str
    cpu_cores: int
    date: str
    rows: list[dict] = field(default_factory=list)
    seconds: float = 0.0

    @classmethod
    def start(cls, root: str, command: str, args) -> "Run":
        import bpy

        settings = {key: value for key, value in vars(args).items()
                    if key not in ("out", "write_docs")}
        return cls(command=command, commit=commit_of(root), settings=settings,
                   blender=bpy.app.version_string, cpu_cores=os.cpu_count() or 0,
                   date=datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"))

    @classmethod
    def load(cls, path: str) -> "Run":
        """A finished run as results.json holds it."""
        with open(path, encoding="utf-8") as stream:
            return cls(**json.load(stream))

    def header(self) -> str:
        """One line: commit, date, Blender, cores and what was rendered."""
        s = self.settings
        return (f"commit {self.commit}, {self.date}, bpy {self.blender}, {self.cpu_cores} CPU "
                f"cores; {s['size']} px, truth {s['samples']} samples x 2 seeds, lights "
                f"{s['light_samples']} samples")

    def as_dict(self) -> dict:
        return {"command": self.command, "commit": self.commit, "settings": self.settings,
                "blender": self.blender, "cpu_cores": self.cpu_cores, "date": self.date,
                "seconds": self.seconds, "rows": self.rows}


def write_results(run: Run, out: str) -> list[str]:
    """results.json (everything) and results.csv (the rows)."""
    with open(os.path.join(out, "results.json"), "w", encoding="utf-8") as stream:
        json.dump(run.as_dict(), stream, indent=1)
    columns = list(dict.fromkeys(key for row in run.rows for key in row))
    with open(os.path.join(out, "results.csv"), "w", newline="", encoding="utf-8") as stream:
        writer = csv.DictWriter(stream, fieldnames=columns)
        writer.writeheader()
        writer.writerows(run.rows)
    return ["results.json", "results.csv"]


def write_all(run: Run, out: str) -> list[str]:
    """Every output of a finished run into `out`; returns their names."""
    written = write_results(run, out)
    plot(run, os.path.join(out, "accuracy_time.png"))
    texts = {"curve.md": table(run), "readme_block.md": readme_block(run)}
    figures = preset_figures(run)
    if figures is not None:
        texts["preset_figures.json"] = json.dumps(figures, indent=1) + "\n"
    else:
        print("not every preset was measured on every scene: no preset_figures.json",
              flush=True)
    for name, text in texts.items():
        with open(os.path.join(out, name), "w", encoding="utf-8") as stream:
            stream.write(text)
    return written + ["accuracy_time.png", *texts]


def write_docs(run: Run, out: str, root: str) -> list[str]:
    """Copy the outputs where the repository keeps them, and the README's block into
    README.md between its markers."""
    if not os.path.isfile(os.path.join(out, "preset_figures.json")):
        raise SystemExit("--write-docs needs every preset measured (all preset resolutions)")
    for name, path in DOCS.items():
        shutil.copyfile(os.path.join(out, name), os.path.join(root, path))
    readme = os.path.join(root, "README.md")
    with open(readme, encoding="utf-8") as stream:
        text = stream.read()
    before, found, rest = text.partition(README_BEGIN)
    _, ended, after = rest.partition(README_END)
    if not found or not ended:
        raise SystemExit(f"README.md lacks the markers {README_BEGIN} ... {README_END}")
    with open(readme, "w", encoding="utf-8") as stream:
        stream.write(before + README_BEGIN + "\n" + readme_block(run) + README_END + after)
    return [*DOCS.values(), "README.md"]


# --- the presets ---------------------------------------------------------------------------


def _preset_rows(run: Run) -> dict:
    """{(preset, light model, scene): row} of the preset points."""
    return {(row["preset"], LIGHT_MODELS[row["method"]], row["scene"]): row
            for row in run.rows if row["preset"]}


def _figures_of(row: dict) -> dict:
    return {"bake_s": round(row["bake_s"], 3), "to_lights_s": round(row["to_lights_s"], 3),
            "lights": row["lights"], "error": round(row["error"], 4),
            "energy": round(row["energy"], 4), "truth_noise": round(row["truth_noise"], 4)}


def preset_figures(run: Run) -> dict | None:
    """The presets' figures as properties/preset_figures.json holds them, or None unless
    every preset was measured in both light models on every scene of the run."""
    found = _preset_rows(run)
    scenes = list(dict.fromkeys(row["scene"] for row in run.rows))
    try:
        presets = {preset: {"resolution": found[preset, "SPOT", scenes[0]]["resolution"],
                            **{model: {scene: _figures_of(found[preset, model, scene])
                                       for scene in scenes} for model in LIGHTS_FOR}}
                   for preset in PRESET_ORDER}
    except KeyError:
        return None
    shown = "cornell" if "cornell" in scenes else scenes[0]
    return {"commit": run.commit, "command": run.command, "date": run.date,
            "blender": run.blender, "cpu_cores": run.cpu_cores,
            "tooltip_scene": shown, "scene_labels": {s: SCENE_LABELS[s] for s in scenes},
            "presets": presets}


def readme_block(run: Run) -> str:
    """The README's figures: each preset in each Lights For choice on each scene."""
    scenes = list(dict.fromkeys(row["scene"] for row in run.rows))
    found = _preset_rows(run)
    resolution = {row["preset"]: row["resolution"] for row in run.rows if row["preset"]}
    noise = ", ".join(f"{SCENE_LABELS[s]} {_noise(run, s):.1%}" for s in scenes)
    lines = [f"The presets are points on today's accuracy/time curve (the plot; every point, "
             "capture to lights and the thesis's curve: [docs/curve.md](docs/curve.md)). Per "
             "scene, Game Engine (spots) / Blender Renders (area lights), both adaptive: the "
             "whole bake's seconds and the error against Cycles' one-bounce truth (4×4-block "
             f"relative L1; the truth's own noise: {noise}), measured by `{run.command}` "
             f"({run.header()}):", "",
             "| preset | " + " | ".join(SCENE_LABELS[s] for s in scenes) + " |",
             "|---|" + "---|" * len(scenes)]
    for preset in PRESET_ORDER:
        cells = []
        for scene in scenes:
            pair = [found.get((preset, model, scene)) for model in LIGHTS_FOR]
            cells.append(" / ".join(f"{row['bake_s']:.1f} s {row['error']:.0%}" if row else "?"
                                    for row in pair))
        lines.append(f"| {preset.title()} (RSM {resolution.get(preset, '?')}) | "
                     + " | ".join(cells) + " |")
    lines += ["", "![Error against the whole bake's time](docs/images/accuracy_time.png)", ""]
    return "\n".join(lines)


def _noise(run: Run, scene: str) -> float:
    return next(row["truth_noise"] for row in run.rows if row["scene"] == scene)


# --- the table -----------------------------------------------------------------------------


def table(run: Run) -> str:
    """docs/curve.md: the command and commit, then every point of the run."""
    scenes = list(dict.fromkeys(row["scene"] for row in run.rows))
    lines = ["# Accuracy against bake time", "",
             "Written by `benchmarks/accuracy_sweep.py --write-docs`; regenerate with:", "",
             f"    .venv/bin/python {run.command}", "",
             f"Measured at {run.header()}; the run took {run.seconds / 60:.0f} min.", "",
             "Error: 4×4-block relative L1 of the lights rendered alone (Cycles) against "
             "Cycles' one-bounce ground truth; energy: their light over the truth's. Whole "
             "bake: capture, clustering, emission and the self-estimate, as the user waits "
             "(the bake's own clock); to lights: without the self-estimate. Presets: "
             f"the median of {run.settings['repeats']} bakes, other points one bake. "
             "Budget: the adaptive light budget (default: 2% of the texels).", "",
             "Truth noise (the second seed against the first): "
             + ", ".join(f"{SCENE_LABELS[s]} {_noise(run, s):.1%}" for s in scenes) + ".", "",
             "![Error against the whole bake's time](images/accuracy_time.png)", "",
             "| scene | method | RSM | budget | preset | lights | whole bake s | to lights s "
             "| error | energy |", "|---|---|---|---|---|---|---|---|---|---|"]
    for row in run.rows:
        budget = str(row["budget"]) if row["budget"] else ("default" if row["method"] != "thesis"
                                                           else "")
        lines.append(f"| {SCENE_LABELS[row['scene']]} | {METHOD_LABELS[row['method']]} | "
                     f"{row['resolution']} | {budget} | {row['preset'].title()} | "
                     f"{row['lights']:,} | {row['bake_s']:.2f} | {row['to_lights_s']:.2f} | "
                     f"{row['error']:.1%} | {row['energy']:.3f} |")
    return "\n".join(lines) + "\n"


# --- the plot ------------------------------------------------------------------------------


def _matplotlib():
    """pyplot (Agg), installed into out/cache/matplotlib on first use: never into the running
    environment, whose NumPy it must not replace."""
    target = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "out",
                          "cache", "matplotlib")
    if target not in sys.path:
        sys.path.append(target)  # after the environment's own packages: its NumPy wins
    try:
        import matplotlib
    except ImportError:
        import numpy

        requirements = os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                    "requirements.txt")
        subprocess.run([sys.executable, "-m", "pip", "install", "--quiet",
                        "--disable-pip-version-check", "--target", target, "-r", requirements,
                        f"numpy=={numpy.__version__}"], check=True)
        import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _curve(axis, rows: list[dict], method: str, budgets: bool) -> None:
    """One method's points on one scene: across resolutions at the default budget (solid),
    or across budgets at one resolution, its default budget last (dashed)."""
    resolutions = {row["resolution"] for row in rows if row["budget"]}
    chosen = [row for row in rows if row["method"] == method
              and (row["resolution"] in resolutions if budgets else not row["budget"])]
    if len(chosen) < (2 if budgets else 1):
        return
    chosen.sort(key=lambda row: (row["lights"], row["resolution"]) if budgets
                else row["resolution"])
    label = (f"{METHOD_LABELS[method]}, budgets at RSM {chosen[0]['resolution']}" if budgets
             else METHOD_LABELS[method])
    axis.plot([row["bake_s"] for row in chosen], [100 * row["error"] for row in chosen],
              linestyle="--" if budgets else "-", marker="s" if budgets else "o",
              markersize=3 if budgets else 4, color=COLOURS[method], alpha=0.8, label=label,
              linewidth=1 if budgets else 1.5)
    for row in chosen:
        if budgets and not row["budget"]:
            continue  # the resolution curve labels it
        text = f"{row['budget']} lights" if budgets else str(row["resolution"])
        axis.annotate(text, (row["bake_s"], 100 * row["error"]), fontsize=6,
                      xytext=(3, 2), textcoords="offset points", color=COLOURS[method])


def _presets(axis, rows: list[dict]) -> None:
    chosen = [row for row in rows if row["preset"]]
    for row in chosen:
        axis.scatter([row["bake_s"]], [100 * row["error"]], marker="*", s=140,
                     color=COLOURS[row["method"]], edgecolors="black", linewidths=0.6,
                     zorder=5)
        axis.annotate(row["preset"].title(), (row["bake_s"], 100 * row["error"]),
                      fontsize=7, fontweight="bold", xytext=(4, -9), textcoords="offset points")
    if chosen:
        axis.scatter([], [], marker="*", s=100, color="white", edgecolors="black",
                     label="presets (default mode of each Lights For)")


def plot(run: Run, path: str) -> None:
    """Error against the whole bake's time, a panel per scene: a line per method, the
    presets as stars, the truth's noise dashed; the commit and command underneath."""
    plt = _matplotlib()
    from matplotlib import ticker

    scenes = list(dict.fromkeys(row["scene"] for row in run.rows))
    columns = min(2, len(scenes))
    lines = (len(scenes) + columns - 1) // columns
    figure, axes = plt.subplots(lines, columns, figsize=(6.2 * columns, 4.4 * lines + 0.7),
                                squeeze=False)
    for axis, scene in zip(axes.flat, scenes):
        rows = [row for row in run.rows if row["scene"] == scene]
        for method in COLOURS:
            _curve(axis, rows, method, budgets=False)
            _curve(axis, rows, method, budgets=True)
        _presets(axis, rows)
        axis.axhline(100 * _noise(run, scene), color="black", linestyle=":", linewidth=1,
                     label="the truth's own noise")
        axis.set_xscale("log")
        axis.xaxis.set_major_formatter(ticker.FuncFormatter(lambda value, _: f"{value:g}"))
        axis.set_ylim(bottom=0)
        axis.set_title(SCENE_LABELS[scene])
        axis.set_xlabel("whole bake (s), as the user waits; labels: RSM resolution, or budget")
        axis.set_ylabel("error: relative L1, 4x4 blocks (%)")
        axis.grid(True, which="both", alpha=0.25)
        axis.legend(fontsize=6)
    for axis in list(axes.flat)[len(scenes):]:
        axis.set_visible(False)
    footer = "\n".join(textwrap.wrap(f"Measured at {run.header()}. Command: {run.command}",
                                     width=int(75 * columns)))
    figure.text(0.01, 0.005, footer, fontsize=7, va="bottom", family="monospace")
    figure.tight_layout(rect=(0, 0.06 if columns > 1 else 0.1, 1, 1))
    figure.savefig(path, dpi=100)
    plt.close(figure)
