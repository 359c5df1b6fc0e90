"""Input checks shared by the scenario loader, the demonstration loader and the command line.

Every user input is checked before anything is built, and a bad one raises an ``InputError``
(a ValueError) whose message is ONE short line naming the file (or flag), the field (or line
and column) and the allowed range. Nothing of a file's content is echoed beyond a short,
truncated value.

Three kinds of checks live here:

- raw files: size limits, UTF-8, and the YAML *event stream* (nesting depth, alias expansion,
  duplicate keys, one document), checked with PyYAML's parser before any YAML object is
  built, so that a few-kB "billion laughs" alias bomb is refused in milliseconds;
- table-driven ranges (``Bound``, ``Choice``, ``Rule``): one row per field, with the reason,
  so the documentation's tables (``ranges_markdown``) and the checks come from the same rows. A
  component's rows live beside it (``camera.CAMERA_NOISE_RANGES``, ...): it checks itself with
  them (``check_component``) and the scenario applies the same rows under its field
  (``Section``);
- command-line flags: seeds, output folders and files (``check_seed``, ``check_output_dir``).
"""

import dataclasses as dc
import math
import os
from pathlib import Path
import tempfile

import numpy as np
import yaml


class InputError(ValueError):
    """A bad user input. ``str(error)`` is one line naming the file or flag, the field and the
    allowed range."""

    def __init__(self, message):
        super().__init__(one_line(message))


MAX_MESSAGE_CHARS = 600
"""Every error message is cut to this length (a path or value may be long)."""

MAX_SCENARIO_BYTES = 64 * 1024
"""Largest scenario (or suite, or overlay) YAML accepted (bytes). The shipped ones are 2-3 kB.
The file is read only after this check (a 5 GB file is refused without reading it)."""
MAX_YAML_NODES = 2000
"""Largest number of YAML nodes after alias expansion (scalars + collections). A shipped
scenario has about 150, one with 100 motion segments about 1300. Drake's loader parses with
PyYAML's pure-Python parser (about 0.1 ms a node on this machine), so this also bounds the
load time (``benchmarks/bench_validation.py``)."""
MAX_YAML_DEPTH = 20
"""Deepest nesting of YAML collections (the scenario schema nests 5 deep)."""

MAX_SEED = 2**31 - 1
"""Largest trial seed: seeds are stored as 32-bit signed integers in results and logs."""


def one_line(text, limit=MAX_MESSAGE_CHARS):
    """``text`` on one line (line breaks become ``"; "``), cut to ``limit`` characters."""
    text = "; ".join(part.strip() for part in str(text).splitlines() if part.strip())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def show(value, limit=60):
    """A short repr of a user value for a message (never more than ``limit`` characters)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, float):
        text = repr(value)
    elif isinstance(value, (list, tuple)) and len(value) > 8:
        text = f"[{len(value)} entries]"
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --- Files. --------------------------------------------------------------------------------


def read_text_file(path, *, what, max_bytes, suffixes=None, error=InputError):
    """The text of the regular file ``path``, after checking that it is one, that its name
    ends in one of ``suffixes`` (if given), its size is at most ``max_bytes`` and it is UTF-8.

    The content is never echoed: a decoding error names the line and the byte offset only.
    """
    path = Path(path)
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise error(f"{path}: a {what} must be a {' or '.join(suffixes)} file")
    try:
        info = path.stat()
    except FileNotFoundError:
        raise error(f"{path}: {what} file not found") from None
    except OSError as e:
        raise error(f"{path}: cannot read the {what} file ({e.strerror})") from None
    if not path.is_file():
        raise error(f"{path}: the {what} is not a regular file")
    if info.st_size > max_bytes:
        raise error(
            f"{path}: the {what} file has {info.st_size} bytes; allowed at most {max_bytes}"
        )
    try:
        with open(path, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as e:
        raise error(f"{path}: cannot read the {what} file ({e.strerror})") from None
    if len(data) > max_bytes:
        raise error(f"{path}: the {what} file has more than {max_bytes} bytes")
    return decode_utf8(data, where=str(path), error=error)


def decode_utf8(data, *, where, error=InputError):
    """``data`` (bytes) decoded as UTF-8; a bad byte is reported by line and offset."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise error(
            f"{where}: line {line}: not UTF-8 text (byte {e.start}); save the file as UTF-8"
        ) from None
    if "\x00" in text:
        line = text.count("\n", 0, text.index("\x00")) + 1
        raise error(f"{where}: line {line}: a NUL character; this is not a text file")
    return text


# --- YAML event stream. --------------------------------------------------------------------


def _event_loader():
    # libyaml's parser when PyYAML was built with it (about 10x faster); the events are the
    # same as the pure-Python parser's that Drake's loader uses afterwards.
    return getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def check_yaml_text(text, *, where, max_nodes=MAX_YAML_NODES, max_depth=MAX_YAML_DEPTH,
                    error=InputError):
    """Checks a YAML text on its parse events, before any object is constructed.

    Refuses: syntax errors (with line and column), more than one document, nesting deeper
    than ``max_depth``, more than ``max_nodes`` nodes once every alias is expanded (an alias
    counts as the size of what it names), a mapping key that is not a plain scalar, and a
    key given twice in one mapping (YAML leaves that undefined; PyYAML keeps the last).
    """
    # One frame per open collection: [is_mapping, nodes before it, keys seen, expecting key,
    # anchor].
    stack = []
    sizes = {}  # anchor -> expanded node count
    total = 0
    documents = 0

    def fail(event, problem):
        mark = event.start_mark
        raise error(f"{where}: line {mark.line + 1}, column {mark.column + 1}: {problem}")

    def value_done():
        if stack and stack[-1][0]:
            stack[-1][3] = True  # The mapping's next node is a key again.

    try:
        for event in yaml.parse(text, Loader=_event_loader()):
            if isinstance(event, yaml.DocumentStartEvent):
                documents += 1
                if documents > 1:
                    fail(event, "more than one YAML document (a second '---')")
                continue
            if not isinstance(event, (yaml.NodeEvent, yaml.CollectionEndEvent)):
                continue
            if isinstance(event, yaml.CollectionEndEvent):
                _, before, _, _, anchor = stack.pop()
                if anchor is not None:
                    sizes[anchor] = total - before
                value_done()
                continue
            is_key = bool(stack) and stack[-1][0] and stack[-1][3]
            if is_key:
                if not isinstance(event, yaml.ScalarEvent):
                    fail(event, "a mapping key must be a plain name, not a list, mapping or "
                                "alias")
                keys = stack[-1][2]
                if event.value in keys:
                    fail(event, f"duplicate key {show(event.value, 40)} (YAML would silently "
                                "keep only the last)")
                keys.add(event.value)
                stack[-1][3] = False
                total += 1
                continue
            if isinstance(event, yaml.AliasEvent):
                if event.anchor not in sizes:
                    fail(event, f"alias *{show(event.anchor, 40)} names no finished anchor")
                total += sizes[event.anchor]
            else:
                total += 1
            if total > max_nodes:
                fail(event, f"more than {max_nodes} YAML nodes after expanding aliases; "
                            f"allowed at most {max_nodes}")
            if isinstance(event, yaml.CollectionStartEvent):
                if len(stack) >= max_depth:
                    fail(event, f"nested deeper than {max_depth} levels")
                stack.append([isinstance(event, yaml.MappingStartEvent), total - 1, set(),
                              True, event.anchor])
                continue
            if isinstance(event, yaml.ScalarEvent) and event.anchor is not None:
                sizes[event.anchor] = 1
            value_done()
    except yaml.YAMLError as e:
        raise error(f"{where}: {yaml_error_message(e, 'YAML syntax error')}") from None
    return total


def yaml_error_message(e, kind="YAML error"):
    """``line L, column C: <kind>: <problem>`` for a PyYAML error, without the snippet of the
    offending line that PyYAML appends."""
    mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
    at = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    problem = getattr(e, "problem", None) or "malformed YAML"
    context = getattr(e, "context", None)
    return f"{at}{kind}: {f'{context}: ' if context else ''}{problem}"


class _RawLoader(_event_loader()):
    """Drake's ``yaml_load_data`` loader (a tag becomes a ``"_tag"`` entry of its mapping) on
    libyaml: the raw checks see what Drake's loader will, in a tenth of the time."""


def _tagged_mapping(loader, tag, node):
    result = loader.construct_mapping(node)
    result["_tag"] = tag
    return result


_RawLoader.add_multi_constructor("", _tagged_mapping)


def load_yaml_raw(text):
    """The untyped YAML data of ``text`` as Drake reads it, keeping root keys that start with
    "_". Call ``check_yaml_text`` first: this builds the (alias-expanded) objects."""
    return yaml.load(text, Loader=_RawLoader)


# --- Table-driven ranges. ------------------------------------------------------------------


def _get(obj, dotted):
    for name in dotted.split("."):
        obj = getattr(obj, name)
    return obj


def _fmt(x):
    if x is None:
        return ""
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return f"{x:g}" if isinstance(x, float) else str(x)


@dc.dataclass(frozen=True)
class Bound:
    """A numeric field (a number, or every entry of a vector) within [lo, hi].

    ``lo`` and ``hi`` may be callables of the object checked, for ranges that depend on the
    model or on other fields; ``doc`` then says in words what the range is. ``shape`` is the
    expected shape of a vector field; ``norm`` bounds its Euclidean norm instead of its entries.
    ``optional``: None is allowed too (an ``Optional`` field left unset).
    """

    field: str
    lo: object = None
    hi: object = None
    unit: str = ""
    why: str = ""
    lo_open: bool = False
    hi_open: bool = False
    shape: tuple = None
    integer: bool = False
    norm: bool = False
    doc: str = ""
    optional: bool = False

    def range_text(self, obj=None):
        try:
            lo = self.lo(obj) if callable(self.lo) else self.lo
            hi = self.hi(obj) if callable(self.hi) else self.hi
        except (AttributeError, TypeError):
            return self.doc  # A range that depends on the object checked.
        text = (("(" if self.lo_open else "[") + _fmt(lo) + ", " + _fmt(hi)
                + (")" if self.hi_open else "]"))
        if lo is None:
            text = ("< " if self.hi_open else "<= ") + _fmt(hi)
        elif hi is None:
            text = ("> " if self.lo_open else ">= ") + _fmt(lo)
        if self.norm:
            text = "norm " + text
        return f"{text} {self.unit}".strip() + (", or null" if self.optional else "")

    def check(self, obj, fail, prefix=""):
        """Calls ``fail(field, problem)`` for a value outside the range."""
        field = prefix + self.field
        value = _get(obj, self.field)
        if value is None and self.optional:
            return
        allowed = f"allowed {self.range_text(obj)}"
        if self.shape is not None:
            array = np.asarray(value)
            if array.shape != self.shape:
                fail(field, f"{show(value)} must have {self.shape[0]} entries; {allowed}")
            entries = [float(np.linalg.norm(array))] if self.norm else array.reshape(-1).tolist()
            if not np.all(np.isfinite(array)):
                fail(field, f"{show(value)} is not finite; {allowed}")
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                fail(field, f"{show(value)} is not a number; {allowed}")
            entries = [value]
        lo = self.lo(obj) if callable(self.lo) else self.lo
        hi = self.hi(obj) if callable(self.hi) else self.hi
        for x in entries:
            if not math.isfinite(x):
                fail(field, f"{show(value)} is not finite; {allowed}")
            if self.integer and int(x) != x:
                fail(field, f"{show(value)} must be a whole number; {allowed}")
            below = lo is not None and (x <= lo if self.lo_open else x < lo)
            above = hi is not None and (x >= hi if self.hi_open else x > hi)
            if below or above:
                reason = f" ({self.why})" if self.why else ""
                fail(field, f"{show(value)} is out of range; {allowed}{reason}")

    def markdown_row(self, prefix=""):
        return f"| `{prefix}{self.field}` | {self.range_text() or self.doc} | {self.why} |"


@dc.dataclass(frozen=True)
class Choice:
    """A field whose value must be one of ``choices`` (a tuple, or a callable giving one)."""

    field: str
    choices: object
    why: str = ""

    def _choices(self):
        return tuple(self.choices() if callable(self.choices) else self.choices)

    def check(self, obj, fail, prefix=""):
        value = _get(obj, self.field)
        choices = self._choices()
        if value not in choices:
            names = ", ".join(str(c) if c != "" else '""' for c in choices)
            fail(prefix + self.field, f"{show(value)} is not allowed; allowed one of {names}")

    def markdown_row(self, prefix=""):
        choices = ", ".join(f"`{c}`" if c != "" else '`""`' for c in self._choices())
        return f"| `{prefix}{self.field}` | one of {choices} | {self.why} |"


@dc.dataclass(frozen=True)
class Rule:
    """A cross-field condition: ``test(obj)`` returns None when fine, else ``(field, problem)``.

    ``doc`` is the range as documented (text, or a callable giving it, e.g. from the model);
    ``why`` the reason.
    """

    field: str
    test: object
    doc: str
    why: str = ""

    def check(self, obj, fail, prefix=""):
        problem = self.test(obj)
        if problem is not None:
            field, message = problem
            fail(prefix + field, message)

    def markdown_row(self, prefix=""):
        doc = self.doc() if callable(self.doc) else self.doc
        return f"| `{prefix}{self.field}` | {doc} | {self.why} |"


@dc.dataclass(frozen=True)
class Section:
    """A field that holds a component (a dataclass with its own range rows): checked and
    documented by the component's rows, each field named under this one (``dct.k``)."""

    field: str
    rows: tuple

    def check(self, obj, fail, prefix=""):
        check_table(_get(obj, self.field), self.rows, fail, f"{prefix}{self.field}.")

    def markdown_row(self, prefix=""):
        return "\n".join(row.markdown_row(f"{prefix}{self.field}.") for row in self.rows)


def leaf_rows(rows):
    """``rows`` with every ``Section`` replaced by its component's rows (one per table line)."""
    for row in rows:
        if isinstance(row, Section):
            yield from leaf_rows(row.rows)
        else:
            yield row


def check_table(obj, rows, fail, prefix=""):
    """Checks ``obj`` against every row (``Bound``, ``Choice``, ``Rule``, ``Section``) in
    order."""
    for row in rows:
        row.check(obj, fail, prefix)


def check_component(obj, rows):
    """Checks a component (a parameter dataclass) against its own range rows, from its
    ``__post_init__``; raises InputError ``<Class>.<field>: <problem>``, the problem worded as
    the scenario loader words it for the same row."""
    name = type(obj).__name__

    def fail(field, problem):
        raise InputError(f"{name}.{field}: {problem}")

    with np.errstate(all="ignore"):  # An overflow is a value out of range, not a warning.
        check_table(obj, rows, fail)


def ranges_markdown(sections):
    """A markdown table of ``sections``: ``[(prefix, rows), ...]``."""
    lines = ["| field | allowed | why |", "|---|---|---|"]
    for prefix, rows in sections:
        lines += [row.markdown_row(prefix) for row in rows]
    return "\n".join(lines)


# --- Command-line flags. -------------------------------------------------------------------


def check_seed(flag, seed):
    """A trial seed within [0, MAX_SEED]."""
    if seed is None:
        return
    if not 0 <= seed <= MAX_SEED:
        raise InputError(f"{flag}: {show(seed)} is out of range; allowed [0, {MAX_SEED}]")


def _nearest_existing(path):
    path = Path(os.path.abspath(path))
    for candidate in (path, *path.parents):
        if os.path.lexists(candidate):
            return candidate
    return Path("/")


def check_output_dir(flag, path, *, files=(), error=InputError):
    """Checks that ``path`` can be written as an output folder, and creates it.

    Refuses a path that exists and is not a folder, a path under a file, and a place where
    no file can be created (read-only, no permission); ``files`` named inside it must not be
    existing folders. Creating the folder and a probe file is the only reliable test (a root
    user passes every permission check, a read-only mount fails only on write).
    """
    path = Path(path)
    try:
        if path.exists() and not path.is_dir():
            raise error(f"{flag}: {path} exists and is not a folder; name a new or existing "
                        "folder")
        existing = _nearest_existing(path)
        if not existing.is_dir():
            raise error(f"{flag}: {path}: {existing} is a file, not a folder")
        for name in files:
            if (path / name).is_dir():
                raise error(f"{flag}: {path / name} is a folder; the trial writes a file there")
            if (path / name).exists() and not os.access(path / name, os.W_OK):
                raise error(f"{flag}: {path / name} exists and is not writable")
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as e:
        raise error(f"{flag}: {path} is not writable ({e.strerror})") from None
    return path


def check_output_file(flag, path, *, error=InputError):
    """Checks that the file ``path`` can be written (creating its folder), without writing it.

    Refuses an existing folder, a parent that is a file, and a read-only place.
    """
    path = Path(path)
    try:
        if path.is_dir():
            raise error(f"{flag}: {path} is a folder; name a file")
        check_output_dir(flag, path.parent, error=error)
        if path.exists() and not os.access(path, os.W_OK):
            raise error(f"{flag}: {path} is not writable")
    except OSError as e:
        raise error(f"{flag}: {path} is not writable ({e.strerror})") from None
    return path
