"""Where a sweep's data lives: one JSON record per trial (the resumable state) and the
tables written from the records (``results.csv``: one row per trial, every metric).

A record is keyed by (scenario, method, attempt, variant, split) and stored as
``OUT/trials/<name>/<method>/<attempt>.json``, where ``<name>`` is the scenario's name, then
``+<variant label>`` for a variant (``variants.variant_label``) and ``+test`` on the test split
(``split``), e.g. ``mixed_disturbance+plant=kinematic+test``: a dev and a test trial never
share a record (a variant label always holds a ``=``, so it never reads as a split). A record
stored before splits (no ``split`` field) is a dev one, in its old place. It is written
atomically as soon as the trial finishes, with the plot series beside it as ``<attempt>.npz``
when kept. A stored record counts as done when its seed, scenario digest, variant and split
are the task's.
"""

import contextlib
import csv
import dataclasses as dc
import fcntl
import json
import os
from pathlib import Path

from dct_drake.metrics import METRICS_VERSION
from dct_drake.validation import InputError
from dct_drake.sweep.split import DEFAULT_SPLIT, split_label, split_of
from dct_drake.sweep.variants import variant_json, variant_label

ROW_KEYS = ("scenario", "category", "method", "estimator", "split", "attempt", "seed",
            "wall_time_s", "error")
"""The leading columns of results.csv; the metric columns follow."""


def trial_name(scenario, variant=(), split=DEFAULT_SPLIT):
    """The scenario's name, then the variant's label and the split's (``split_label``), each
    after a ``+``, when they have one."""
    labels = [label for label in (variant_label(variant), split_label(split)) if label]
    return "+".join([scenario, *labels])


def record_path(out_dir, scenario, method, attempt, variant=(), split=DEFAULT_SPLIT):
    return (Path(out_dir) / "trials" / trial_name(scenario, variant, split) / method
            / f"{attempt}.json")


def series_path(out_dir, scenario, method, attempt, variant=(), split=DEFAULT_SPLIT):
    return record_path(out_dir, scenario, method, attempt, variant, split).with_suffix(".npz")


def write_atomically(path, write):
    """Calls ``write(tmp)`` on a temporary name beside ``path``, then renames it to ``path``:
    a killed run leaves either the old file or the new one, never half of one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)


def store_record(out_dir, record):
    """Writes a finished trial's record (and its ``"series"``, popped from it, as .npz)."""
    import numpy as np

    key = (record["scenario"], record["method"], record["attempt"], record.get("variant", ()),
           split_of(record))
    series = record.pop("series", None)
    if series is not None:
        # np.savez appends ".npz" to a name without it; keep the temporary name as given.
        def write_npz(tmp):
            with open(tmp, "wb") as f:
                np.savez_compressed(f, **series)

        write_atomically(series_path(out_dir, *key), write_npz)
    write_atomically(
        record_path(out_dir, *key),
        lambda tmp: tmp.write_text(json.dumps(record, indent=1) + "\n"),
    )


def load_done(out_dir, task):
    """The stored record of ``task`` if it is complete and still valid, else None."""
    path = record_path(out_dir, *task.key)
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if record.get("seed") != task.seed or record.get("scenario_digest") != task.digest:
        return None
    if split_of(record) != task.split:
        return None
    # Records written before variants existed: with trial options, they ran another variant.
    if record.get("variant", []) != variant_json(task.variant) or record.get("options"):
        return None
    # Metrics computed by older definitions (e.g. the post-disturbance-only overshoot count)
    # would mix into the tables: run those trials again.
    metrics = record.get("metrics")
    if metrics is not None and metrics.get("metrics_version") != METRICS_VERSION:
        return None
    if task.keep_series and not record["error"] and not series_path(out_dir, *task.key).is_file():
        return None
    record["category"] = task.category
    return record


# --- results.csv. --------------------------------------------------------------------------


def metric_columns():
    """The metric columns of results.csv: every TrialMetrics field but the row keys, with
    ``position_error_xyz_mm`` split into ``position_error_{x,y,z}_mm``."""
    from dct_drake.metrics import TrialMetrics

    columns = []
    for field in dc.fields(TrialMetrics):
        if field.name in ("scenario", "method", "seed"):
            continue
        if field.name == "position_error_xyz_mm":
            columns += [f"position_error_{axis}_mm" for axis in "xyz"]
        else:
            columns.append(field.name)
    return columns


def record_to_row(record):
    """A results.csv row (dict) of a trial record. A trial that raised has ``success`` False
    and empty metrics; an unsettled one an empty ``duration_s``; a metric the record lacks
    (written by an older version) is None; a record without a split is dev, one without an
    estimator (before the shared estimator) has "" (the method's own then)."""
    given = {"split": split_of(record), "estimator": record.get("estimator", "")}
    row = {key: given[key] if key in given else record[key] for key in ROW_KEYS}
    metrics = dict(record["metrics"] or {})
    xyz = metrics.pop("position_error_xyz_mm", None) or [None] * 3
    for axis, value in zip("xyz", xyz):
        metrics[f"position_error_{axis}_mm"] = value
    for column in metric_columns():
        row[column] = metrics.get(column)
    if record["error"]:
        row["success"] = False
    return row


def write_table(path, rows, *, columns=None, exclude=()):
    """Writes ``rows`` (dicts) as a CSV table, atomically; a missing or None value is empty.
    ``columns`` default to every key of the rows, in the order first seen, but ``exclude``."""
    if columns is None:
        columns = list(dict.fromkeys(k for row in rows for k in row if k not in exclude))

    def write(tmp):
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns)
            writer.writeheader()
            for row in rows:
                writer.writerow({k: "" if row.get(k) is None else row[k] for k in columns})

    write_atomically(Path(path), write)


def write_results_csv(path, rows):
    """Writes ``rows`` with the columns ``ROW_KEYS + metric_columns()``; None is empty."""
    write_table(path, rows, columns=list(ROW_KEYS) + metric_columns())


_TEXT_COLUMNS = ("scenario", "category", "method", "estimator", "split", "error",
                 "variant")


def _parse_cell(text):
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    for parse in (int, float):
        try:
            return parse(text)
        except ValueError:
            pass
    return text


def read_results_csv(path):
    """The rows of a results.csv (``write_results_csv``) with Python values back: empty is
    None, True/False are booleans, numbers are int or float; the tables need nothing else."""
    with open(path, newline="") as f:
        return [
            {key: (text if key in _TEXT_COLUMNS else _parse_cell(text))
             for key, text in row.items()}
            for row in csv.DictReader(f)
        ]


LOCK_FILE = ".lock"
"""The file in a sweep's folder that a running sweep holds locked (its pid inside)."""


class OutputBusy(InputError):
    """Another sweep is running on the same folder."""


@contextlib.contextmanager
def locked_out_dir(out_dir):
    """Holds ``out_dir``'s lock while the sweep runs: a second sweep on the same folder is
    refused (``OutputBusy``) instead of running alongside the first and racing its records.
    The lock is the kernel's (``flock``), so it goes with the process however that ends."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / LOCK_FILE
    handle = open(path, "a+")
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            raise OutputBusy(f"--out: {out_dir} is in use by a running sweep (pid {holder}); "
                             "wait for it to finish or choose another folder") from None
        handle.seek(0)
        handle.truncate()
        handle.write(str(os.getpid()))
        handle.flush()
        yield
    finally:
        handle.close()
