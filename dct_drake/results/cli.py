"""``dct-drake results TOOL``: the tools over stored results, as subcommands. Each tool's module
is imported when it runs, so that the command line itself stays light."""

from pathlib import Path

from dct_drake.validation import InputError


def _existing(flag, path):
    if not Path(path).is_file():
        raise InputError(f"results: {flag} {path}: file not found")


def _same(args):
    from dct_drake.results.same import same_main

    _existing("OLD", args.old)
    _existing("NEW", args.new)
    return same_main(args)


def _compare(args):
    from dct_drake.results.compare import compare_main

    _existing("OLD", args.old)
    _existing("NEW", args.new)
    return compare_main(args)


def _merge(args):
    from dct_drake.results.merge import merge_main

    _existing("BASE", args.base)
    _existing("NEW", args.new)
    return merge_main(args)


def _rows(args):
    from dct_drake.results.table_rows import table_rows_main

    _existing("RESULTS", args.results)
    return table_rows_main(args)


def _bounds(args):
    from dct_drake.results.settling import settling_bounds_main

    _existing("RESULTS", args.results)
    return settling_bounds_main(args)


def _timeline(args):
    from dct_drake.results.timeline import timeline_main

    return timeline_main(args)


def _tables(args):
    from dct_drake.sweep.tables import run_tables

    _existing("RESULTS", args.results)
    return run_tables(args)


def _credit(args):
    from dct_drake.results.credit import credit_main

    _existing("FILTERED", args.filtered)
    _existing("RAW", args.raw)
    return credit_main(args)


def _scorecard(args):
    from dct_drake.results.scorecard import scorecard_main

    return scorecard_main(args)


def _breaking(args):
    import csv

    from dct_drake.faults import breaking_points_markdown

    _existing("BREAKING_POINTS", args.breaking_points)
    with open(args.breaking_points, newline="") as f:
        rows = list(csv.DictReader(f))
    missing = {"method", "axis", "maximum", "breaking_level", "passing_level"} - set(
        rows[0] if rows else ())
    if missing:
        raise InputError(f"results breaking: {args.breaking_points}: no column(s) "
                         f"{', '.join(sorted(missing))} (not a breaking_points.csv)")
    table = breaking_points_markdown(rows)
    print(table, end="")
    if args.out is not None:
        args.out.write_text(table)
    return 0


def _report(args):
    from dct_drake.results.report import report_main

    return report_main(args)


def add_results_commands(commands):
    """Adds ``results`` and its tools to the ``dct-drake`` subparsers ``commands``."""
    from dct_drake.sweep.tables import add_tables_arguments

    results = commands.add_parser(
        "results", help="tools over stored results: compare, merge, table rows, bounds, ..."
    )
    tools = results.add_subparsers(dest="results_command", metavar="TOOL", required=True)

    same = tools.add_parser(
        "same", help="are two results.csv identical trial by trial (machine timings aside)?")
    same.add_argument("old", type=Path, help="results.csv before the change")
    same.add_argument("new", type=Path, help="results.csv after it")
    same.set_defaults(func=_same)

    compare = tools.add_parser("compare", help="two results.csv side by side, per method")
    compare.add_argument("old", type=Path)
    compare.add_argument("new", type=Path)
    compare.add_argument("--trials", default=None, metavar="METHOD",
                         help="also METHOD's trials one by one, and what changed")
    compare.set_defaults(func=_compare)

    merge = tools.add_parser("merge", help="a re-run's trials merged into a results.csv")
    merge.add_argument("base", type=Path, help="results.csv of the whole sweep")
    merge.add_argument("new", type=Path, help="results.csv of the re-run")
    merge.add_argument("--out", type=Path, required=True, help="merged results.csv to write")
    merge.set_defaults(func=_merge)

    rows = tools.add_parser("rows", help="the results page's Table I rows of a results.csv")
    rows.add_argument("results", type=Path)
    rows.add_argument("methods", help="comma-separated, in table order")
    rows.set_defaults(func=_rows)

    bounds = tools.add_parser("bounds", help="settling time against the physical bound")
    bounds.add_argument("results", type=Path)
    bounds.add_argument("--suite", type=Path, default=None,
                        help="the suite whose scenarios the trials ran (default: the shipped)")
    bounds.add_argument("--csv", type=Path, default=None, help="write the per-trial bounds")
    bounds.set_defaults(func=_bounds)

    timeline = tools.add_parser("timeline", help="one trial, what it did over time")
    timeline.add_argument("scenario", help="a scenario file or a shipped scenario's name")
    timeline.add_argument("method")
    timeline.add_argument("--plant", choices=("kinematic", "dynamic"), default="kinematic")
    timeline.add_argument("--seed", type=int, default=None, help="default: the scenario's")
    timeline.add_argument("--profile", choices=("marker", "learned_keypoints"), default=None,
                          help="the detector error model; default: the scenario's")
    timeline.add_argument("--step", type=float, default=1.0, help="seconds between rows")
    timeline.set_defaults(func=_timeline)

    credit = tools.add_parser(
        "credit", help="what the shared goal filter buys each method, and ours over the best")
    credit.add_argument("filtered", type=Path, help="results.csv of the run on the filtered goal")
    credit.add_argument("raw", type=Path, help="results.csv of the same trials, --estimator raw")
    credit.add_argument("--methods", default=None, help="comma-separated, in table order")
    credit.add_argument("--ours", default="dct", help="the method credited (default: dct)")
    credit.add_argument("--out", type=Path, default=None, help="also write the table here")
    credit.set_defaults(func=_credit)

    scorecard = tools.add_parser(
        "scorecard", help="the paper's claims judged on results.csv tables, paired by trial")
    scorecard.add_argument("--table", action="append", metavar="LABEL=PATH",
                           help="a Table I results.csv and its label (repeatable)")
    scorecard.add_argument("--obstacles", action="append", metavar="LABEL=PATH",
                           help="an obstacle-suite results.csv and its label (repeatable)")
    scorecard.add_argument("--out", type=Path, default=None, help="also write the table here")
    scorecard.set_defaults(func=_scorecard)

    tables = tools.add_parser("tables", help="the bench tables of a results.csv")
    add_tables_arguments(tables)
    tables.set_defaults(func=_tables)

    breaking = tools.add_parser(
        "breaking", help="the breaking points of faults --to-break as a Markdown table")
    breaking.add_argument("breaking_points", type=Path, help="its breaking_points.csv")
    breaking.add_argument("--out", type=Path, default=None, help="also write the table here")
    breaking.set_defaults(func=_breaking)

    report = tools.add_parser(
        "report", help="the documentation's results pages from the experiment records")
    report.add_argument("--experiments", type=Path, default=Path("experiments"),
                        help="the folder of records, one subfolder each (default: experiments)")
    report.add_argument("--out", type=Path, default=Path("out/report"),
                        help="where to write index.md, a page per record and its figures "
                        "(default: out/report; the site builds the same pages itself)")
    report.set_defaults(func=_report)
