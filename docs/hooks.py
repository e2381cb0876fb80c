"""MkDocs hooks: the pages made from the toolkit itself when the site is built.

- ``api/<package>.md``: one entry per public name (the package's ``__all__``),
  rendered by mkdocstrings from its docstring, so the reference cannot miss a name;
- ``figures/truck.png``: the truck drawn from the model's parameters;
- ``results/*.md`` and ``benchmarks.md``: the tables and figures the toolkit's
  own commands wrote (``docs/generate_results.py``), with the date, machine and
  command of each; nothing on them is typed by hand;
- ``changelog.md``: CHANGELOG.md.
"""

from __future__ import annotations

import importlib
import inspect
import json
from pathlib import Path

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "docs" / "results" / "data"
PACKAGES = {
    "suspension": "The plant and its numerics: the truck, roads, simulation, analysis, "
    "hardware (sensors, actuators, conditions), scores, generated C and FMU.",
    "controllers": "The controllers, their synthesis, estimators and the registry of designs.",
    "scenarios": "What drives the truck and runs it: the closed loop, scenarios, "
    "comparisons, studies, tuning.",
}


# ---------------------------------------------------------------- API reference


def home_package(package: str, name: str) -> str:
    """The documented package a public name is rendered under: the first of
    :data:`PACKAGES` whose ``__all__`` holds the very same object (a name
    ``scenarios`` re-exports from ``suspension`` is rendered once, there)."""
    obj = getattr(importlib.import_module(package), name)
    for other in PACKAGES:
        module = importlib.import_module(other)
        if name in module.__all__ and getattr(module, name) is obj:
            return other
    return package


def public_entries(package: str) -> list[tuple[str, str, str]]:
    """``(name, kind, dotted path mkdocstrings renders)`` for every name in ``__all__``;
    kind "Re-exported" for the names rendered under another package."""
    module = importlib.import_module(package)
    lazy = getattr(module, "_LAZY", {})
    entries = []
    for name in module.__all__:
        obj = getattr(module, name)
        home = home_package(package, name)
        if home != package:
            entries.append((name, "Re-exported", home))
            continue
        if inspect.isclass(obj):
            kind = "Classes"
        elif inspect.isfunction(obj) or inspect.isbuiltin(obj):
            kind = "Functions"
        elif inspect.ismodule(obj):
            kind = "Modules"
        else:
            kind = "Constants"
        if kind in ("Classes", "Functions") and getattr(obj, "__module__", None):
            path = f"{obj.__module__}.{obj.__qualname__}"
        elif kind == "Modules":
            path = obj.__name__
        else:  # a value: where the package takes it from
            path = f"{lazy.get(name, package)}.{name}"
        entries.append((name, kind, path))
    return entries


def api_page(package: str) -> str:
    lines = [
        f"# `{package}`",
        "",
        PACKAGES[package],
        "",
        f"Every public name of `{package}` (its `__all__`), imported as "
        f"`from {package} import NAME`.",
        "",
    ]
    entries = public_entries(package)
    for kind in ("Classes", "Functions", "Constants", "Modules"):
        group = [e for e in entries if e[1] == kind]
        if not group:
            continue
        lines += [f"## {kind}", ""]
        for name, _, path in group:
            lines += [
                f"::: {path}",
                "    options:",
                "      heading_level: 3",
                f'      toc_label: "{name}"',
                "",
            ]
    again = [e for e in entries if e[1] == "Re-exported"]
    if again:
        lines += ["## Re-exported", ""]
        for name, _, home in again:
            path = next(p for n, _, p in public_entries(home) if n == name)
            link = f"[`{home}.{name}`]({home}.md#{path})"
            lines.append(f"- `{package}.{name}`: the same object as {link}")
        lines.append("")
    return "\n".join(lines)


# ---------------------------------------------------------------- results pages


def _record(folder: Path) -> dict | None:
    try:
        return json.loads((folder / "run.json").read_text())
    except (OSError, ValueError):
        return None


def _provenance(record: dict) -> list[str]:
    m = record["machine"]
    lines = [
        '!!! info "Where these numbers come from"',
        f"    Written by the toolkit on {record['date']} on {m['cpu']} ({m['cores']} cores, "
        f"{m['system']}, Python {m['python']}), truck-suspension {record['toolkit_version']} "
        f"at commit `{record['commit']}`; regenerate with "
        f"`python docs/generate_results.py {record['result']}`.",
        "",
        "    | command | wall time |",
        "    |---|---|",
    ]
    for run in record["runs"]:
        command = run["command"].replace("|", "\\|")
        lines.append(f"    | `{command}` | {run['wall_s']:.0f} s |")
    return [*lines, ""]


def _missing(result: str) -> str:
    return (
        f"No result files yet: run `python docs/generate_results.py {result}` "
        "and build the site again."
    )


def _figures(folder: Path, prefix: str) -> list[str]:
    return [f"![{png.stem}]({prefix}{png.name})" for png in sorted(folder.glob("*.png"))] + [""]


def _markdown_body(path: Path) -> list[str]:
    """A Markdown file the toolkit wrote, its headings moved two levels down."""
    out = []
    for line in path.read_text().splitlines():
        out.append("##" + line if line.startswith("#") else line)
    return [*out, ""]


def results_page(result: str, title: str, intro: str) -> str:
    folder = DATA / result
    record = _record(folder)
    lines = [f"# {title}", "", intro, ""]
    if record is None:
        return "\n".join([*lines, _missing(result), ""])
    lines += _provenance(record)
    for run in record["runs"]:
        sub = folder if run["folder"] == result else folder / run["folder"]
        prefix = "data/" + result + "/" + ("" if sub == folder else run["folder"] + "/")
        if sub != folder:
            lines += [f"## {run['folder']}", "", f"`{run['command']}`", ""]
        for name in ("scorecard.md", "summary.md"):
            if (sub / name).exists():
                lines += _markdown_body(sub / name)
        lines += _figures(sub, prefix)
    return "\n".join(lines)


def benchmarks_page() -> str:
    folder = DATA / "benchmarks"
    record = _record(folder)
    lines = [
        "# Benchmarks",
        "",
        "Runnable scripts in `benchmarks/`, each printing a table with ratios against "
        "a baseline measured in the same run (the machines are shared: compare rows "
        "of one run, not runs of different days). Below, what each printed when the "
        "site's results were made.",
        "",
    ]
    if record is None:
        return "\n".join([*lines, _missing("benchmarks"), ""])
    lines += _provenance(record)
    for run in record["runs"]:
        sub = folder / run["folder"]
        text = (sub / "stdout.txt").read_text() if (sub / "stdout.txt").exists() else ""
        lines += [f"## `{run['command']}`", "", "```text", text.rstrip(), "```", ""]
        lines += _figures(sub, f"results/data/benchmarks/{run['folder']}/")
    return "\n".join(lines)


RESULT_PAGES = {
    "comparison": (
        "The main comparison",
        "The main job, `truck-suspension compare`: every built-in controller on the "
        "default scenario (ISO 8608 class C road at 20 m/s, 20 s, the realistic loop). "
        "What each column means: [Getting started](../getting-started.md).",
    ),
    "scenarios": (
        "Other scenarios",
        "The same controllers on the other shipped scenarios, seed 0, the fixed-step engine.",
    ),
    "robustness": (
        "Robustness",
        "The shipped `robustness` study: every family's default (and its scheduled or "
        "robust variant) on plants and loops its design was not told about. "
        "See [Robustness](../guides/robustness.md).",
    ),
    "seeds": (
        "Over road seeds",
        "The shipped `seeds-iso-c` study: the spread over 20 seeds of the ISO C road.",
    ),
}


# ---------------------------------------------------------------- the hooks


def _replace(files: Files, config, src_uri: str, content: str | bytes) -> None:
    old = files.get_file_from_path(src_uri)
    if old is not None:
        files.remove(old)
    files.append(File.generated(config, src_uri, content=content))


def on_files(files: Files, config) -> Files:
    for package in PACKAGES:
        _replace(files, config, f"api/{package}.md", api_page(package))
    for result, (title, intro) in RESULT_PAGES.items():
        _replace(files, config, f"results/{result}.md", results_page(result, title, intro))
    _replace(files, config, "benchmarks.md", benchmarks_page())
    changelog = (ROOT / "CHANGELOG.md").read_text()
    _replace(files, config, "changelog.md", changelog)
    _replace(files, config, "figures/truck.png", _truck_png())
    return files


def _truck_png() -> bytes:
    """The truck as the toolkit draws it now, as PNG bytes."""
    import tempfile

    from suspension.truck.drawing import draw_truck

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "truck.png"
        draw_truck(path=path)
        return path.read_bytes()
