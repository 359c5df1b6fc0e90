"""Where a sweep's data lives: one JSON record per trial (the resumable state) and the
tables written from the records (``results.csv``: one row per trial, every metric).

A record is keyed by (scenario, method, attempt, variant, split) and stored as
``OUT/trials/<name>/<method>/<attempt>.json``, where ``<name>`` is the scenario's name, then
``+<variant label>`` for a variant (``variants.variant_label``) and ``+test`` on the test split
(``split``), e.g. ``mixed_disturbance+plant=kinematic+test``: a dev and a test trial never
share a record (a variant label always holds a ``=``, so it never reads as a split). A name
longer than ``MAX_FOLDER_BYTES`` (many overrides) is cut and ends in ``~`` and a hash of the
whole name (``trial_folder``): file systems refuse names over 255 bytes. A record
stored before splits (no ``split`` field) is a dev one, in its old place. It is written
atomically as soon as the trial finishes (a temporary file in the same folder, flushed to
disk, renamed over), with the plot series beside it as ``<attempt>.npz`` when kept. A stored
record counts as done when its seed, scenario digest, variant and split are the task's. On a
resume, a record that is not one of its trial (cut short, not JSON, the wrong shape, another
trial's) and one of another version of its scenario (another digest: its file or
``--duration`` changed) are set aside, not overwritten (``set_aside``), and the trial runs again.
"""

import contextlib
import csv
import dataclasses as dc
import fcntl
import hashlib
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


MAX_FOLDER_BYTES = 200
"""The longest trial folder name kept whole (bytes; ext4 and most others allow 255)."""


def trial_folder(scenario, variant=(), split=DEFAULT_SPLIT):
    """The folder of a trial's records: ``trial_name``, or when that is longer than
    ``MAX_FOLDER_BYTES``, its first bytes, ``~`` and 16 hex digits of its SHA-256 (the record
    inside holds the whole variant, which a resume checks)."""
    name = trial_name(scenario, variant, split)
    encoded = name.encode()
    if len(encoded) <= MAX_FOLDER_BYTES:
        return name
    digest = hashlib.sha256(encoded).hexdigest()[:16]
    head = encoded[:MAX_FOLDER_BYTES - 17].decode(errors="ignore")
    return f"{head}~{digest}"


def record_path(out_dir, scenario, method, attempt, variant=(), split=DEFAULT_SPLIT):
    return (Path(out_dir) / "trials" / trial_folder(scenario, variant, split) / method
            / f"{attempt}.json")


def series_path(out_dir, scenario, method, attempt, variant=(), split=DEFAULT_SPLIT):
    return record_path(out_dir, scenario, method, attempt, variant, split).with_suffix(".npz")


TMP_SUFFIX = ".tmp"
"""The ending of a file being written (``write_atomically``); one left by a killed run is
removed when the next run takes the folder (``remove_temporaries``)."""


class StoreError(RuntimeError):
    """Reading or writing under the sweep's folder failed (e.g. a full disk): the records
    stored before stay valid, and a re-run resumes from them."""


class BadRecord(ValueError):
    """A stored file that is not a record of the trial in whose place it is (``problem``
    says why); the sweep sets it aside and runs the trial again."""

    def __init__(self, path, problem):
        super().__init__(f"{path}: {problem}")
        self.path, self.problem = Path(path), problem


class ScenarioChanged(ValueError):
    """A stored record of another version of its scenario (``digest``: the stored one's);
    the sweep sets it aside and runs the trial again."""

    def __init__(self, path, digest):
        super().__init__(f"{path}: stored for scenario digest {digest}")
        self.path, self.digest = Path(path), digest


def write_atomically(path, write):
    """Calls ``write(tmp)`` on a temporary name beside ``path``, flushes it to disk and renames
    it to ``path``: a killed run leaves either the old file or the new one, never half of one.
    When writing fails the temporary file is removed; an ``OSError`` (a full disk) becomes a
    ``StoreError`` naming ``path``."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}{TMP_SUFFIX}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            write(tmp)
            with open(tmp, "rb") as f:
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        _fsync_folder(path.parent)
    except OSError as e:
        raise StoreError(f"cannot write {path}: {e.strerror or e}") from e


def _fsync_folder(folder):
    """Flushes ``folder``'s entries (a rename) to disk, where the filesystem can (some network
    ones refuse a folder's fsync; the rename stands either way)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def save_figure(fig, path, **kwargs):
    """``fig.savefig`` to ``path`` atomically (``write_atomically``), in the format of its
    suffix."""
    path = Path(path)
    write_atomically(path, lambda tmp: fig.savefig(tmp, format=path.suffix[1:], **kwargs))


def remove_temporaries(out_dir):
    """Removes the temporary files a killed run left in ``out_dir`` (see ``write_atomically``);
    only the sweep holding the folder's lock may call it. Returns how many."""
    out_dir = Path(out_dir)
    leftovers = [*out_dir.glob(f".*{TMP_SUFFIX}"), *out_dir.glob(f"trials/*/*/.*{TMP_SUFFIX}")]
    for path in leftovers:
        path.unlink(missing_ok=True)
    return len(leftovers)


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


_NUMBER = (int, float)
RECORD_FIELDS = {
    "scenario": str, "method": str, "attempt": int, "seed": int, "scenario_digest": str,
    "error": (str, type(None)), "metrics": (dict, type(None)), "wall_time_s": _NUMBER,
}
"""The fields every stored record has, with their JSON types: what resuming and results.csv
read."""


def read_record(path):
    """The record stored at ``path``; raises ``BadRecord`` when the file is not one (empty, cut
    short, not JSON, not an object, or a field of ``RECORD_FIELDS`` missing or mistyped)."""
    path = Path(path)
    try:
        text = path.read_bytes().decode()
    except OSError as e:
        raise StoreError(f"cannot read {path}: {e.strerror or e}") from e
    except UnicodeDecodeError:
        raise BadRecord(path, "not UTF-8 text") from None
    if not text.strip():
        raise BadRecord(path, "empty file")
    try:
        record = json.loads(text)
    except ValueError as e:
        raise BadRecord(path, f"not JSON, cut short? ({e.msg} at line {e.lineno})") from None
    if not isinstance(record, dict):
        raise BadRecord(path, f"a JSON {type(record).__name__}, not a record (an object)")
    for field, types in RECORD_FIELDS.items():
        if field not in record:
            raise BadRecord(path, f"no {field!r} field")
        value = record[field]
        if isinstance(value, bool) or not isinstance(value, types):
            raise BadRecord(path, f"{field!r} is {json.dumps(value)[:40]}, of the wrong type")
    if not record["error"] and record["metrics"] is None:
        raise BadRecord(path, "no metrics, and no error either")
    return record


def load_done(out_dir, task):
    """The stored record of ``task`` if it is complete and still valid, else None (not stored,
    or stale: run it again). Raises ``BadRecord`` when the file in its place is not a record
    of it (see ``read_record``; or another trial's: its scenario, method, attempt, split,
    variant or seed are not the task's), ``ScenarioChanged`` when it is one of another version
    of its scenario; the caller sets those aside (``set_aside``)."""
    path = record_path(out_dir, *task.key)
    if not path.is_file():
        return None
    record = read_record(path)
    identity = {"scenario": (record["scenario"], task.scenario),
                "method": (record["method"], task.method),
                "attempt": (record["attempt"], task.attempt),
                "split": (split_of(record), task.split)}
    # Records written before variants existed have none (and are a base trial's).
    if "variant" in record:
        identity["variant"] = (record["variant"], variant_json(task.variant))
    for field, (stored, wanted) in identity.items():
        if stored != wanted:
            raise BadRecord(path, f"the record of another trial ({field} {stored!r}, "
                                  f"not {wanted!r})")
    if record["scenario_digest"] != task.digest:
        raise ScenarioChanged(path, record["scenario_digest"])
    if record["seed"] != task.seed:
        raise BadRecord(path, f"the record of another trial (seed {record['seed']}, "
                              f"not {task.seed})")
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


def set_aside(path, tag):
    """Renames the record at ``path`` (and its series beside it) to ``<name>.<tag>-<n>``, ``n``
    the first number free for both, so that nothing stored is lost; returns the new path."""
    path = Path(path)
    series = path.with_suffix(".npz")
    n = 1
    while (path.with_name(f"{path.name}.{tag}-{n}").exists()
           or series.with_name(f"{series.name}.{tag}-{n}").exists()):
        n += 1
    aside = path.with_name(f"{path.name}.{tag}-{n}")
    try:
        if series.is_file():
            os.replace(series, series.with_name(f"{series.name}.{tag}-{n}"))
        os.replace(path, aside)
    except OSError as e:
        raise StoreError(f"cannot move {path} aside: {e.strerror or e}") from e
    return aside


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
    path = out_dir / LOCK_FILE
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        handle = open(path, "a+")
    except OSError as e:
        raise StoreError(f"cannot write {path}: {e.strerror or e}") from e
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            raise OutputBusy(f"--out: {out_dir} is in use by a running sweep (pid {holder}); "
                             "wait for it to finish or choose another folder") from None
        try:
            handle.seek(0)
            handle.truncate()
            handle.write(str(os.getpid()))
            handle.flush()
        except OSError as e:
            raise StoreError(f"cannot write {path}: {e.strerror or e}") from e
        yield
    finally:
        handle.close()
