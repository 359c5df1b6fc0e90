"""Reference pages generated from the code: the input ranges, the methods, the command line.

Each function returns a markdown page built from the rows the package itself uses: the range
rows the loaders check (``validation.Bound``, ``Choice``, ``Rule``), the method registry's
``MethodSpec``s and the ``dct-drake`` argument parser. The documentation site's hook
(``docs/hooks/generated_pages.py``) writes them at build time and
``scripts/input_ranges.py`` prints the ranges, so none of them can drift from what runs.
"""

import argparse
from pathlib import Path

from dct_drake.cli import RECORD_MAX_DURATION_S, _make_parser
from dct_drake.faults import FAULTS_RANGES
from dct_drake.models import scenarios_dir
from dct_drake.methods.registry import BUILTIN_METHODS, PAPER_METHODS
from dct_drake.recorder import MAX_LOG_BYTES
from dct_drake.scenario import input_ranges_markdown, load_scenario
from dct_drake.suite import load_suite
from dct_drake.sweep.cli import MAX_ATTEMPTS, MAX_WORKERS
from dct_drake.sweep.split import SPLITS, TEST_SEED_OFFSET
from dct_drake.validation import (
    MAX_SCENARIO_BYTES,
    MAX_SEED,
    MAX_YAML_DEPTH,
    MAX_YAML_NODES,
    ranges_markdown,
)
from dct_drake.verify_arguments import VERIFY_RANGES


def _cell(text):
    """``text`` as one markdown table cell (no line break, no bare ``|``)."""
    return " ".join(str(text).split()).replace("|", "\\|")


def scenario_ranges_table():
    """Every scenario and demonstration field's row (``field | allowed | why``)."""
    return input_ranges_markdown(method_names=[spec.name for spec in BUILTIN_METHODS])


def flag_ranges_table():
    """The files' and flags' checks that are not a scenario field (``input | allowed | why``):
    files, the trial and bench flags, ``--split``, ``record-demo`` and ``faults``."""
    dev, test = SPLITS
    rows = [
        ("scenario / suite / overlay YAML",
         f"a regular UTF-8 file of at most {MAX_SCENARIO_BYTES // 1024} KiB, one document, at "
         f"most {MAX_YAML_NODES} nodes after alias expansion, nested at most {MAX_YAML_DEPTH} "
         "deep, no key twice in a mapping, keys plain text",
         "checked on the raw text and the YAML events before any object is built (an alias "
         "bomb is refused in under a millisecond); duplicate keys would silently keep the "
         "last"),
        ("`run --seed`", f"[0, {MAX_SEED}]", "32-bit seeds in the results"),
        ("`run --out`, `demo --out`, `bench --out`",
         "a folder that is new or exists, is writable (a probe file is created), and holds no "
         "folder named like an output file",
         "checked (and created) before the trial, so results are never lost"),
        ("`run --html`", "a writable file path, not a folder", "as `--out`"),
        ("`bench --attempts`", f"[1, {MAX_ATTEMPTS}]", ""),
        ("`bench --workers`", f"[0, {MAX_WORKERS}]", ""),
        ("`bench --duration`", "> 0, then the scenario's `duration_s` range", ""),
        ("`bench --reference`", "one of `--methods`", "the paired table's reference"),
        ("`run/bench --override KEY=VALUE`",
         "KEY a dotted scenario field path, VALUE YAML; then that field's range",
         "bench: checked on every scenario before any trial; the trials are a variant, "
         "stored apart"),
        ("`run --attempt`", f"[0, {TEST_SEED_OFFSET}), not with `--seed`",
         "the seed `bench` gives that attempt on `--split`"),
        ("`run/bench/faults --split`",
         f"`{dev}` (default; seed = scenario seed + attempt) or `{test}` (seed = scenario "
         f"seed + {TEST_SEED_OFFSET} + attempt)",
         "tune on the dev seeds, report the test seeds once; the two are stored apart"),
        ("`record-demo --duration`", f"(0, {RECORD_MAX_DURATION_S:g}] s", "real time"),
        ("`record-demo --out`", "a writable `.csv` file path", "the demonstration format"),
        ("`record-demo --from-log`",
         f"a regular `.npz` of at most {MAX_LOG_BYTES // 2**20} MiB with `t` (n,) increasing "
         "and `X_WE` (n, 12), finite", "a `log.npz` of `dct-drake run`"),
    ]
    lines = ["| input | allowed | why |", "|---|---|---|"]
    lines += [f"| {_cell(a)} | {_cell(b)} | {_cell(c)} |" for a, b, c in rows]
    lines += ranges_markdown([("faults --", FAULTS_RANGES)]).splitlines()[2:]
    return "\n".join(lines)


def verify_ranges_table():
    """The ``dct-drake verify`` flags' rows."""
    table = ranges_markdown([("--", VERIFY_RANGES)])
    return table.replace("--eta_range", "--eta-range").replace("--goal_amplitude",
                                                             "--goal-amplitude")


def input_ranges_page():
    """The "Input ranges" reference page: every checked field and flag, one row per check."""
    return "\n".join([
        "# Input ranges (generated)",
        "",
        "Every scenario field, demonstration file and flag is checked before a trial is built "
        "(`dct_drake/scenario.py`, `demos.py`, `validation.py`, `verify_arguments.py`). This "
        "page is generated when the site is built, from the rows those checks use "
        "(`dct_drake.reference`; `python scripts/input_ranges.py` prints the same tables), so "
        "it cannot drift from them. A field with several rows has several checks. How to read "
        "and extend them: [Scenarios and input ranges](../scenarios.md).",
        "",
        "## Scenario and demonstration fields",
        "",
        scenario_ranges_table(),
        "",
        "## Files and flags",
        "",
        flag_ranges_table(),
        "",
        "## `dct-drake verify` flags",
        "",
        verify_ranges_table(),
        "",
    ])


def methods_table():
    """The built-in methods (``BUILTIN_METHODS``): name, category, estimator, overlay,
    description."""
    lines = ["| method | category | estimator | overlay | description |",
             "|---|---|---|---|---|"]
    for spec in BUILTIN_METHODS:
        name = f"`{spec.name}`" + (" \\*" if spec.name in PAPER_METHODS else "")
        overlay = f"`{_flow(spec.overlay)}`" if spec.overlay else ""
        lines.append(f"| {name} | {_cell(spec.category)} | `{spec.estimator}` | "
                     f"{_cell(overlay)} | {_cell(spec.description)} |")
    return "\n".join(lines)


def _flow(mapping):
    """A mapping as a YAML flow mapping (how a scenario would write it)."""
    items = []
    for key, value in mapping.items():
        if isinstance(value, dict):
            text = _flow(value)
        elif isinstance(value, bool):
            text = "true" if value else "false"
        else:
            text = repr(value) if isinstance(value, str) else f"{value:g}"
        items.append(f"{key}: {text}")
    return "{" + ", ".join(items) + "}"


def methods_page():
    """The "Methods registry" reference page."""
    return "\n".join([
        "# Methods registry (generated)",
        "",
        "Every method shipped in `dct_drake.methods.registry.BUILTIN_METHODS`, in the order "
        "of `METHODS`, generated when the site is built (`dct_drake.reference`). *estimator*: "
        "the goal estimate the method reads unless the trial sets one for every method "
        "(`estimator:`, `--estimator`); *overlay*: the scenario fields the method changes for "
        "its own factory. \\*: the default comparison of `dct-drake bench` "
        "(`PAPER_METHODS`). Methods added by an installed package's entry point or by an "
        "import string are not listed. What the methods do: [Methods](../methods.md).",
        "",
        methods_table(),
        "",
    ])


def _subcommands(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {choice.dest: choice.help for choice in action._choices_actions}
            return [(name, sub, helps.get(name, "")) for name, sub in action.choices.items()]
    return []


def _arguments_table(parser):
    lines = ["| argument | values | default | what |", "|---|---|---|---|"]
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction,
                               argparse._VersionAction)):
            continue
        if action.option_strings:
            name = ", ".join(action.option_strings)
            metavar = action.metavar or (action.dest.upper() if action.nargs != 0 else "")
        else:
            name, metavar = action.metavar or action.dest, ""
        if action.choices is not None:
            values = ", ".join(f"`{c}`" for c in action.choices)
        elif action.nargs == 0:
            values = "flag"
        else:
            values = f"`{metavar}`" if metavar else ""
            if action.nargs not in (None, 0, 1) and metavar:
                values += f" ({action.nargs})"
        default = action.default
        if default is None or default is argparse.SUPPRESS or action.nargs == 0 or (
                default == [] or action.required):
            default = "required" if action.required else ""
        else:
            default = f"`{default}`"
        help_text = (action.help or "") % {"default": action.default, "prog": parser.prog}
        lines.append(f"| `{name}` | {_cell(values)} | {_cell(default)} | {_cell(help_text)} |")
    return "\n".join(lines)


def commands_page():
    """The "Command line" reference page: every ``dct-drake`` command and its arguments, from
    the argument parser itself."""
    parser = _make_parser()
    parts = [
        "# Command line (generated)",
        "",
        "Every `dct-drake` command and its arguments, generated when the site is built from "
        "the argument parser itself (`dct_drake.reference`); `dct-drake COMMAND --help` "
        "prints the same. The ranges the values are checked against: "
        "[Input ranges](input-ranges.md). Exit codes: [Sweeps and clusters]"
        "(../sweeps.md#exit-codes).",
        "",
    ]

    def add(prefix, parser, level):
        for name, sub, help_text in _subcommands(parser):
            parts.extend([f"{'#' * level} `{prefix} {name}`", "", _cell(help_text) + ".", ""])
            if len(sub._actions) > 1:
                parts.extend([_arguments_table(sub), ""])
            add(f"{prefix} {name}", sub, level + 1)

    add("dct-drake", parser, 2)
    return "\n".join(parts)


def scenarios_table(folder=None):
    """Every scenario file of ``folder`` (default: the shipped ones): its name, category, the
    suites that list it, its duration and its own ``description``."""
    folder = Path(folder) if folder is not None else Path(scenarios_dir())
    suites = {}
    for path in sorted(folder.glob("*_suite.yaml")):
        for entry in load_suite(path).scenarios:
            suites.setdefault(Path(entry.file).resolve(), []).append(f"`{path.stem}`")
    lines = ["| scenario | category | suites | duration (s) | description |",
             "|---|---|---|---:|---|"]
    for path in sorted(folder.glob("*.yaml")):
        if path.stem.endswith("_suite"):
            continue
        scenario = load_scenario(path)
        lines.append(f"| `{scenario.name}` | {_cell(scenario.category)} | "
                     f"{', '.join(suites.get(path.resolve(), []))} | "
                     f"{scenario.duration_s:g} | {_cell(scenario.description)} |")
    return "\n".join(lines)


def scenarios_page():
    """The "Shipped scenarios" reference page."""
    return "\n".join([
        "# Shipped scenarios (generated)",
        "",
        "Every scenario under `scenarios/`, loaded (and so checked) when the site is built "
        "(`dct_drake.reference`): its category, the suite files that list it "
        "(`paper_suite`: Table I; `obstacle_suite`: the obstacle ablation; "
        "`obstacle_moving_suite`: moving obstacles; `rendered_suite`: the rendered camera) "
        "and its own `description`. `dct-drake run NAME` finds one by name from any folder. "
        "How to write one: [Scenarios and input ranges](../scenarios.md).",
        "",
        scenarios_table(),
        "",
    ])


PAGES = {
    "reference/scenarios.md": scenarios_page,
    "reference/input-ranges.md": input_ranges_page,
    "reference/methods.md": methods_page,
    "reference/commands.md": commands_page,
}
"""The generated pages: path in the site's sources -> the function that writes it."""
