"""The documentation's results pages, generated from the experiment records under
``experiments/`` (``dct-drake results report``).

A record is a folder ``experiments/<id>/`` whose ``README.md`` starts with a ``# title`` and has
six labelled paragraphs, each starting with its label in bold: ``**Question.**``,
``**Command.**``, ``**Commit.**``, ``**Split.**``, ``**Result.**`` and ``**Decision.**`` (a
plural, a trailing word or none of the period are fine: ``**Commands**``, ``**Result**
(table.md)``). The split paragraph's first word is ``dev``, ``test`` or ``none``. A record that
is not to be cited says so in a quote starting ``> **Out of date``. Every ``results.csv`` in the
folder (at any depth) holds bench trials, as ``dct-drake bench`` writes them; any other file is
shown or listed as it is.

Each record's page is its README, then per ``results.csv`` a figure (success rate and settling
time per method) and the bench's tables (``sweep.tables.format_tables``, paired against
``dct`` where it ran) computed from the rows, so that no number on the page is copied from
prose; then the record's other files: Markdown included, short text shown, figures embedded,
the rest listed. The index (``index.md``) lists the records with their split and status.

The pages are generated at every documentation build by the MkDocs hook
(``docs/hooks/generated_pages.py``) rather than committed, so a page cannot disagree with its
record and a new record needs no more than its folder; ``dct-drake results report --out DIR``
writes the same pages to a folder, to read or check them without building the site.
"""

import csv
import dataclasses as dc
import hashlib
import io
import math
import re
import shutil
from pathlib import Path

from dct_drake.validation import InputError

LABELS = ("Question", "Command", "Commit", "Split", "Result", "Decision")
"""The labelled paragraphs every record's README has, in the usual order."""

SPLIT_WORDS = ("dev", "test", "none")
"""The first word of a record's split paragraph: the seeds its trials ran (``none``: no seeds,
e.g. a timing or an equivalence check)."""

REQUIRED_COLUMNS = ("scenario", "category", "method", "attempt", "error", "success",
                    "duration_s", "position_error_mm", "overshoot_oscillation")
"""The results.csv columns the tables read."""

REFERENCE = "dct"
"""The method the tables pair the others against, where it ran beside others."""

MAX_TEXT_BYTES = 16_000
"""Text files up to this size are shown on the page; larger ones are listed."""

_LABEL = re.compile(r"^\*\*(" + "|".join(LABELS) + r")s?\b[^*]*\*\*\s*(.*)")
_TEXT_SUFFIXES = (".txt", ".jsonl", ".sh", ".py", ".json", ".csv")


class RecordError(InputError):
    """A malformed experiment record; the message names the file and what is wrong."""


@dc.dataclass(frozen=True, kw_only=True)
class Record:
    """One experiment record, as its README states it."""

    id: str
    folder: Path
    title: str
    split: str
    """One of ``SPLIT_WORDS``."""
    out_of_date: bool
    readme: str


def read_record(folder):
    """The Record of ``folder``; raises RecordError naming the file and the problem."""
    folder = Path(folder)
    readme_path = folder / "README.md"
    if not readme_path.is_file():
        raise RecordError(f"{readme_path}: not found; every experiment record has a README.md")
    text = readme_path.read_text(encoding="utf-8")
    lines = text.splitlines()
    if not lines or not lines[0].startswith("# "):
        raise RecordError(f"{readme_path}: line 1 must be the record's title ('# ...')")
    found = {}
    for line in lines:
        match = _LABEL.match(line)
        if match:
            found.setdefault(match.group(1), match.group(2))
    missing = [label for label in LABELS if label not in found]
    if missing:
        raise RecordError(
            f"{readme_path}: no paragraph starting **{missing[0]}.** (missing: "
            f"{', '.join(missing)}); a record states {', '.join(LABELS)}")
    first = re.findall(r"[A-Za-z]+", found["Split"])
    split = first[0].lower() if first else ""
    if split not in SPLIT_WORDS:
        raise RecordError(
            f"{readme_path}: the **Split.** paragraph must start with one of "
            f"{', '.join(SPLIT_WORDS)}, not {found['Split'][:40]!r}")
    return Record(
        id=folder.name, folder=folder, title=lines[0][2:].strip(), split=split,
        out_of_date=any(line.startswith("> **Out of date") for line in lines), readme=text)


def read_records(experiments_dir):
    """Every record under ``experiments_dir`` (its subfolders, by name)."""
    experiments_dir = Path(experiments_dir)
    if not experiments_dir.is_dir():
        raise RecordError(f"{experiments_dir}: not a folder of experiment records")
    return [read_record(folder) for folder in sorted(experiments_dir.iterdir())
            if folder.is_dir() and not folder.name.startswith((".", "_"))]


def read_bench_rows(path):
    """The rows of a record's results.csv (``sweep.store.read_results_csv``), checked to have
    the columns the tables read and at least one row."""
    from dct_drake.sweep.store import read_results_csv

    with open(path, newline="", encoding="utf-8") as f:
        header = next(csv.reader(f), [])
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise RecordError(f"{path}: not bench trials (as dct-drake bench writes them): no "
                          f"column {', '.join(missing)}")
    rows = read_results_csv(path)
    if not rows:
        raise RecordError(f"{path}: no trial rows")
    for line, row in enumerate(rows, start=2):
        if not isinstance(row["attempt"], int) or not isinstance(row["success"], bool):
            raise RecordError(f"{path}: line {line}: attempt must be an integer and success "
                              f"True or False, not {row['attempt']!r}, {row['success']!r}")
    return rows


def _groups(rows):
    """``[(label, rows)]``: the rows per variant and split (the tables pair one at a time)."""
    from dct_drake.sweep.split import split_of

    groups = {}
    for row in rows:
        key = (row.get("variant") or "", split_of(row))
        groups.setdefault(key, []).append(row)
    if len(groups) == 1:
        return [("", rows)]
    return [(", ".join(p for p in (f"variant {v}" if v else "", f"{s} split") if p), group)
            for (v, s), group in groups.items()]


def _demoted(markdown, levels):
    """``markdown`` with its headings ``levels`` deeper (fenced code left alone)."""
    out, fenced = [], False
    for line in markdown.splitlines():
        if line.startswith(("```", "~~~")):
            fenced = not fenced
        if not fenced and re.match(r"#+ ", line):
            line = "#" * levels + line
        out.append(line)
    return "\n".join(out)


def bench_tables(rows, *, n_boot=10000):
    """Markdown of the bench's tables of ``rows`` (``sweep.tables.format_tables``), one set
    per variant and split, paired against ``REFERENCE`` where it ran beside other methods."""
    from dct_drake.sweep.tables import format_tables

    parts = []
    for label, group in _groups(rows):
        methods = set(row["method"] for row in group)
        reference = REFERENCE if REFERENCE in methods and len(methods) > 1 else None
        text = format_tables(group, reference=reference, n_boot=n_boot)
        text = text.removeprefix("# Tracking benchmark\n")
        if label:
            parts.append(f"#### {label.capitalize()}\n")
        parts.append(_demoted(text, 3 if label else 2).strip() + "\n")
    return "\n".join(parts)


def sr_duration_figure(rows, title):
    """PNG bytes of a two-panel figure: per method (and variant) the success rate with its
    95 % Wilson interval, and the settling time of the successes (mean ± sd)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dct_drake.sweep.statistics import mean_sd, succeeded, wilson_interval

    keys = list(dict.fromkeys((row["method"], row.get("variant") or "") for row in rows))
    # Of a variant's label (``a=1+b=2``), only the values of the parts that differ.
    parts = {v: v.split("+") for _, v in keys}
    common = set.intersection(*(set(p) for p in parts.values()))
    shown = {v: ", ".join(p.split("=")[-1] for p in ps if p not in common)
             for v, ps in parts.items()}
    labels = [m if not shown[v] else f"{m} ({shown[v]})" for m, v in keys]
    sr, sr_err, dur, dur_sd = [], [[], []], [], []
    for key in keys:
        mine = [r for r in rows if (r["method"], r.get("variant") or "") == key]
        ok = [r for r in mine if succeeded(r)]
        p = len(ok) / len(mine)
        low, high = wilson_interval(len(ok), len(mine))
        sr.append(100 * p)
        sr_err[0].append(100 * max(0.0, p - low))
        sr_err[1].append(100 * max(0.0, high - p))
        mean, sd = mean_sd(float(r["duration_s"]) for r in ok)
        dur.append(0.0 if math.isnan(mean) else mean)
        dur_sd.append(0.0 if math.isnan(sd) else sd)
    fig, (ax_sr, ax_dur) = plt.subplots(1, 2, sharey=True, layout="constrained",
                                        figsize=(8.0, 1.2 + 0.28 * len(keys)))
    y = list(range(len(keys)))
    ax_sr.barh(y, sr, xerr=sr_err, capsize=2, color="tab:blue")
    ax_sr.set_xlim(0, 105)
    ax_sr.set_xlabel("SR (%), 95 % Wilson interval")
    ax_dur.barh(y, dur, xerr=dur_sd, capsize=2, color="tab:orange")
    ax_dur.set_xlabel("Dur. of the successes (s), mean ± sd")
    ax_sr.set_yticks(y, labels, fontsize="small")
    ax_sr.invert_yaxis()
    fig.suptitle(title, fontsize="medium")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    return buffer.getvalue()


def _code_block(text, language=""):
    fence = "````" if "```" in text else "```"
    return f"{fence}{language}\n{text.rstrip()}\n{fence}"


def record_page(record, *, n_boot=10000):
    """``(markdown, figures)`` of ``record``'s page; figures ``{name: PNG bytes}``, which the
    page shows as ``<record id>/<name>``."""
    folder = record.folder
    files = sorted(p for p in folder.rglob("*") if p.is_file() and p.name != "README.md"
                   and "__pycache__" not in p.parts and not p.name.startswith("."))
    tables = [p for p in files if p.name == "results.csv"]
    page = [record.readme.rstrip(), ""]
    figures = {}
    if tables:
        page += ["## Tables from the trials", ""]
    for path in tables:
        relative = path.relative_to(folder)
        rows = read_bench_rows(path)
        if record.split in ("dev", "test"):
            from dct_drake.sweep.split import split_of

            other = next((r for r in rows if split_of(r) != record.split), None)
            if other is not None:
                raise RecordError(
                    f"{path}: a trial of the {split_of(other)} split ({other['scenario']}, "
                    f"{other['method']}, attempt {other['attempt']}) in a record whose README "
                    f"says **Split.** {record.split}")
        name = "sr-duration.png" if len(tables) == 1 else (
            "-".join(relative.parent.parts) + "-sr-duration.png")
        figures[name] = sr_duration_figure(rows, f"{record.id}: {relative}")
        command = f"dct-drake results tables experiments/{record.id}/{relative}"
        if any(r["method"] == REFERENCE for r in rows):
            command += f" --reference {REFERENCE}"
        page += [f"### `{relative}`", "",
                 f"{len(rows)} trials; the tables below are computed from these rows at every "
                 f"build (`{command}` prints them).", "",
                 f"![Success rate and settling time per method, {relative}]"
                 f"({record.id}/{name})", ""]
        try:
            page += [bench_tables(rows, n_boot=n_boot), ""]
        except (ValueError, KeyError, TypeError) as e:
            raise RecordError(f"{path}: the tables cannot be computed: {e}") from None
    others = []
    for path in files:
        relative = path.relative_to(folder)
        if path.name == "results.csv":
            continue
        if path.name == "table.md" and (path.parent / "results.csv").is_file():
            others += [f"### `{relative}`", "",
                       "The bench's tables as written when it ran (regenerated above from "
                       "the rows).", ""]
        elif path.suffix == ".md":
            others += [f"### `{relative}`", "",
                       _demoted(path.read_text(encoding="utf-8"), 3).strip(), ""]
        elif path.suffix == ".png":
            name = "-".join(relative.parts)
            figures[name] = path.read_bytes()
            others += [f"### `{relative}`", "", f"![{relative}]({record.id}/{name})", ""]
        elif path.suffix in _TEXT_SUFFIXES and path.stat().st_size <= MAX_TEXT_BYTES:
            language = {".py": "python", ".sh": "bash", ".json": "json"}.get(path.suffix, "")
            others += [f"### `{relative}`", "",
                       _code_block(path.read_text(encoding="utf-8"), language), ""]
        else:
            others += [f"### `{relative}`", "",
                       f"{path.stat().st_size / 1000:.0f} kB, in the repository.", ""]
    if others:
        page += ["## The record's files", "", *others]
    return "\n".join(page).rstrip() + "\n", figures


def records_table(records, *, link_prefix=""):
    """Markdown lines of the index of ``records``: each linked to its page
    (``link_prefix + id + ".md"``), with its split and whether it may be cited."""
    lines = ["| Record | Split | Status | Title |", "|---|---|---|---|"]
    for r in records:
        status = "**out of date, do not cite**" if r.out_of_date else "current"
        lines.append(f"| [{r.id}]({link_prefix}{r.id}.md) | {r.split} | {status} | "
                     f"{r.title.replace('|', '/')} |")
    return lines


def _cache_key(record, n_boot):
    """A digest of everything ``record``'s page depends on: its files and the code that makes
    the page (this module and the tables' and statistics' modules)."""
    from dct_drake.sweep import statistics, store, tables

    digest = hashlib.sha256(f"n_boot={n_boot}".encode())
    for module in (__file__, tables.__file__, statistics.__file__, store.__file__):
        digest.update(Path(module).read_bytes())
    for path in sorted(p for p in record.folder.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(record.folder)).encode() + b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _cached_page(record, n_boot, cache_dir):
    """``record_page`` through ``cache_dir`` (one folder per record and digest), so that an
    unchanged record's tables are not computed again at every documentation build."""
    if cache_dir is None:
        return record_page(record, n_boot=n_boot)
    entry = Path(cache_dir) / f"{record.id}-{_cache_key(record, n_boot)}"
    if (entry / "page.md").is_file():
        figures = {p.name: p.read_bytes() for p in sorted((entry / "figures").glob("*.png"))}
        return (entry / "page.md").read_text(encoding="utf-8"), figures
    page, figures = record_page(record, n_boot=n_boot)
    for stale in Path(cache_dir).glob(f"{record.id}-*"):
        if stale.name.rsplit("-", 1)[0] == record.id:
            shutil.rmtree(stale)
    (entry / "figures").mkdir(parents=True)
    for name, data in figures.items():
        (entry / "figures" / name).write_bytes(data)
    (entry / "page.md").write_text(page, encoding="utf-8")
    return page, figures


def report_files(experiments_dir, *, n_boot=10000, cache_dir=None):
    """``{relative path: str | bytes}``: ``index.md``, each record's ``<id>.md`` and its
    figures ``<id>/<name>.png``. With ``cache_dir``, an unchanged record's page and figures
    are read from there (``_cached_page``)."""
    records = read_records(experiments_dir)
    files = {"index.md": "\n".join([
        "# Experiment records", "",
        f"Generated from `{Path(experiments_dir).name}/` by `dct-drake results report`.", "",
        *records_table(records)]) + "\n"}
    for record in records:
        page, figures = _cached_page(record, n_boot, cache_dir)
        files[f"{record.id}.md"] = page
        for name, data in figures.items():
            files[f"{record.id}/{name}"] = data
    return files


def write_report(experiments_dir, out_dir, *, n_boot=10000):
    """Writes ``report_files`` under ``out_dir``; returns the paths written."""
    out_dir = Path(out_dir)
    written = []
    for relative, content in report_files(experiments_dir, n_boot=n_boot).items():
        path = out_dir / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
        written.append(path)
    return written


def report_main(args):
    """``dct-drake results report``: returns 0 (a malformed record raises RecordError)."""
    written = write_report(args.experiments, args.out)
    pages = sum(1 for p in written if p.suffix == ".md")
    print(f"wrote {pages} pages and {len(written) - pages} figures to {args.out} "
          f"(index: {Path(args.out) / 'index.md'})")
    return 0
