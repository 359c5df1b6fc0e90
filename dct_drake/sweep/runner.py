"""The sweep engine: ``run_tasks`` runs the trials of a sweep that are not stored yet, on one
executor, storing each record as it finishes; ``run_bench`` is the bench on top of it (its
records to results.csv, table.md and figures). ``dct-drake faults`` and the noise sweep write
their own tables from the same records."""

import dataclasses as dc
from pathlib import Path
import re
import sys

from dct_drake.sweep.executors import LocalExecutor
from dct_drake.sweep.figures import write_figures
from dct_drake.sweep.split import DEFAULT_SPLIT, split_of
from dct_drake.sweep.store import (
    ROW_KEYS, BadRecord, ScenarioChanged, load_done, locked_out_dir, metric_columns,
    record_to_row, remove_temporaries, set_aside, store_record, trial_name, write_atomically,
    write_results_csv, write_table)
from dct_drake.sweep.tables import format_tables
from dct_drake.sweep.tasks import make_tasks
from dct_drake.sweep.variants import as_variant, variant_label

DEFAULT_OUT = Path("out") / "bench"
DEFAULT_ATTEMPTS = 10


@dc.dataclass(kw_only=True)
class BenchSummary:
    """What a bench run did and wrote."""

    out_dir: Path
    total: int
    """Trials in the sweep (scenarios x methods x attempts)."""
    ran: int
    """Trials simulated by this run."""
    skipped: int
    """Trials found done in ``out_dir`` and not run again."""
    errors: int
    """Trials (run now or before) that raised."""
    not_run: int = 0
    """Trials lost to a broken worker or pool (not recorded; a re-run retries them)."""
    corrupt: int = 0
    """Stored files that were not records of their trials, set aside and run again."""
    changed: int = 0
    """Stored records of another version of their scenario, set aside and run again."""
    rows: list = dc.field(default_factory=list)
    """One ``results.csv`` row (dict) per trial, in sweep order."""
    table_md: str = ""


def progress_line(k, n, record):
    """The one-line outcome of a finished trial, ``[k/n] scenario[+variant][+test] method
    attempt a: ...``."""
    if record["error"]:
        outcome = f"ERROR {record['error'][:120]}"
    else:
        m = record["metrics"]
        settle = "not settled" if m["duration_s"] is None else f"{m['duration_s']:.2f} s"
        outcome = f"{'SUCCESS' if m['success'] else 'FAILURE'} {settle}"
    name = trial_name(record["scenario"], record.get("variant", ()), split_of(record))
    return (
        f"[{k}/{n}] {name} {record['method']} attempt {record['attempt']}: "
        f"{outcome} (wall {record['wall_time_s']:.1f} s)"
    )


@dc.dataclass(kw_only=True)
class SweepRun:
    """What ``run_tasks`` found stored and ran."""

    records: dict
    """The record of every done trial, by ``TrialTask.key``."""
    lost: dict
    """Why a trial was not run (a broken worker or pool, another scenario file), by key."""
    total: int
    """Distinct trials of the sweep (tasks with one key are one trial)."""
    ran: int
    """Trials simulated by this run."""
    skipped: int
    """Trials found done in the store and not run again."""
    corrupt: int = 0
    """Stored files that were not records of their trials (``store.BadRecord``), set aside."""
    changed: int = 0
    """Stored records of another version of their scenario (``store.ScenarioChanged``), set
    aside."""


def run_tasks(tasks, *, out_dir, executor=None, workers=None, name="bench", lock=True,
              stored_only=False):
    """Runs the ``tasks`` not yet stored in ``out_dir`` on ``executor`` (entered here, only
    when a trial is pending; default ``LocalExecutor(workers=workers)``), storing each record
    as it finishes; returns a SweepRun. Tasks with the same key are one trial, run once.
    ``name`` heads the progress lines. The folder is locked meanwhile (``locked_out_dir``:
    a second sweep on it is refused); on Ctrl-C the trials stored so far stay stored and the
    ``KeyboardInterrupt`` goes on to the caller. A stored file that is not its trial's record,
    or a record of another version of its scenario, is set aside (``store.set_aside``), said on
    stderr, and its trial runs again. A failed write (a full disk) raises ``StoreError``; the
    records stored before it stay valid. ``lock=False``: the caller holds the lock already
    (a search that runs several rounds of trials on one folder). ``stored_only``: run
    nothing; the tasks not stored come back lost, "not in the store" (a report of what a
    paused or unfinished sweep has found so far)."""
    out_dir = Path(out_dir)
    run = dict(out_dir=out_dir, executor=executor, workers=workers, name=name,
               stored_only=stored_only)
    if not lock:
        return _run_tasks(tasks, **run)
    with locked_out_dir(out_dir):
        return _run_tasks(tasks, **run)


NOT_STORED = "not in the store (--stored-only)"
"""Why a task of a ``stored_only`` run was not run."""


def _run_tasks(tasks, *, out_dir, executor, workers, name, stored_only):
    from tqdm import tqdm

    unique = {}
    for task in tasks:
        unique.setdefault(task.key, task)
    unique = list(unique.values())
    remove_temporaries(out_dir)
    records, corrupt, changed = _load_stored(unique, out_dir, name)
    lost = {}
    skipped = len(records)
    if skipped:
        print(f"resuming: {skipped} of {len(unique)} trials already in {out_dir}",
              file=sys.stderr)
    pending = [task for task in unique if task.key not in records]
    if pending and stored_only:
        print(f"{name}: {len(pending)} trial(s) not in {out_dir}, not run (--stored-only)",
              file=sys.stderr)
        lost = dict.fromkeys((task.key for task in pending), NOT_STORED)
    elif pending:
        if executor is None:
            executor = LocalExecutor(workers=workers)
        print(f"{name}: {len(pending)} trial(s) to run on {executor.description}",
              file=sys.stderr)
        # disable=None: a live bar on a terminal only; logs get the per-trial lines alone.
        with executor, tqdm(total=len(unique), initial=skipped, unit="trial", file=sys.stderr,
                            disable=None, dynamic_ncols=True, desc=name) as bar:
            for done in executor.run(pending):
                task = done.task
                if done.record is None:
                    lost[task.key] = done.lost
                    bar.write(f"{name}: {trial_name(task.scenario, task.variant, task.split)} "
                              f"{task.method} {task.attempt} not run: {done.lost}",
                              file=sys.stderr)
                else:
                    store_record(out_dir, done.record)
                    records[task.key] = done.record
                    bar.write(progress_line(len(records), len(unique), done.record),
                              file=sys.stderr)
                bar.update(1)
    return SweepRun(records=records, lost=lost, total=len(unique),
                    ran=len(unique) - skipped - len(lost), skipped=skipped,
                    corrupt=corrupt, changed=changed)


def _load_stored(tasks, out_dir, name):
    """The done records of ``tasks`` in ``out_dir`` (by key), the count of files set aside as
    not their trial's records, and that of records of another version of their scenario set
    aside; says each on stderr (the second once per scenario)."""
    records, corrupt, changed = {}, 0, {}
    for task in tasks:
        try:
            record = load_done(out_dir, task)
        except BadRecord as bad:
            aside = set_aside(bad.path, "corrupt")
            print(f"{name}: {bad.path}: {bad.problem}; moved to {aside.name}, the trial runs "
                  "again", file=sys.stderr)
            corrupt += 1
        except ScenarioChanged as stale:
            set_aside(stale.path, f"scenario-{_safe(stale.digest)}")
            group = (task.scenario, task.scenario_path, stale.digest, task.digest)
            changed[group] = changed.get(group, 0) + 1
        else:
            if record is not None:
                records[task.key] = record
    for (scenario, path, old, new), n in changed.items():
        print(f"{name}: {scenario} ({path}) is not the scenario that {n} stored trial(s) ran "
              f"(digest {old}, now {new}: its file or --duration changed); they run again, "
              f"the old records kept as <attempt>.json.scenario-{_safe(old)}-<n>",
              file=sys.stderr)
    return records, corrupt, sum(changed.values())


def _safe(text):
    """``text`` as a part of a file name."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", str(text))[:40]


def run_bench(scenarios, methods, *, attempts=DEFAULT_ATTEMPTS, workers=None, out_dir=DEFAULT_OUT,
              duration_s=None, executor=None, variant=(), variants=None, reference=None,
              split=DEFAULT_SPLIT):
    """Runs the sweep (resuming from ``out_dir``), writes the results, returns a BenchSummary.

    ``scenarios`` are ``BenchScenario``s; ``duration_s`` overrides every scenario's duration
    (s); ``variant`` is applied to every trial's scenario (``variants``, e.g. the arm model).
    ``variants``, when given, replaces it with several, each trial run in each (e.g. both
    commanders in one run): results.csv then has a ``variant`` column and table.md one set of
    tables per variant; the figures are the first variant's.
    Trials run on ``executor`` (see ``executors``; entered here, only when a trial is pending),
    by default ``LocalExecutor(workers=workers)``: ``workers`` processes (default
    ``os.cpu_count()``; 0 runs every trial in this process). ``reference``: a method to add
    the ablation and paired-difference tables of. ``split``: the seeds (``split``; dev for
    tuning, test for the reported tables); the split's trials are stored apart from the other's.
    """
    out_dir = Path(out_dir)
    variants = [as_variant(variant)] if variants is None else [as_variant(v) for v in variants]
    tasks = make_tasks(scenarios, methods, attempts, duration_s=duration_s, variants=variants,
                       split=split)
    run = run_tasks(tasks, out_dir=out_dir, executor=executor, workers=workers)
    ordered = [run.records[task.key] for task in tasks if task.key in run.records]
    rows = [record_to_row(record) for record in ordered]
    if len(variants) == 1:
        write_results_csv(out_dir / "results.csv", rows)
        table_md = format_tables(rows, methods=methods, reference=reference)
    else:
        labels = [variant_label(as_variant(record["variant"])) for record in ordered]
        for row, label in zip(rows, labels):
            row["variant"] = label
        write_table(out_dir / "results.csv", rows,
                    columns=[*ROW_KEYS, "variant", *metric_columns()])
        table_md = "".join(
            f"# Variant {variant_label(v) or '(as loaded)'}\n\n" + format_tables(
                [row for row in rows if row["variant"] == variant_label(v)],
                methods=methods, reference=reference) + "\n"
            for v in variants)
    write_atomically(out_dir / "table.md", lambda tmp: tmp.write_text(table_md))
    write_figures(out_dir, rows if len(variants) == 1 else [
        row for row in rows if row["variant"] == variant_label(variants[0])],
        scenarios=scenarios, methods=methods, variant=variants[0], split=split)
    return BenchSummary(
        out_dir=out_dir,
        total=run.total,
        ran=run.ran,
        skipped=run.skipped,
        errors=sum(1 for row in rows if row["error"]),
        not_run=len(run.lost),
        corrupt=run.corrupt,
        changed=run.changed,
        rows=rows,
        table_md=table_md,
    )
