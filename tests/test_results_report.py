"""``dct-drake results report``: the results pages of a small hand-made experiments folder, its
tables computed from the rows, and the errors of malformed records, each naming the file."""

from pathlib import Path

import pytest

from dct_drake.cli import main
from dct_drake.results.report import RecordError, read_records, report_files
from dct_drake.sweep.store import write_results_csv

REPO = Path(__file__).resolve().parents[1]

README = """# Two methods on two scenarios

**Question.** Which of dct and pbvs succeeds more often here?

**Command.** `dct-drake bench --scenarios a b --methods dct,pbvs --attempts 1`

**Commit.** abc1234.

**Split.** {split} (attempt 0).

**Result.** See the tables.

**Decision.** None.
"""


def _trial(method, scenario, success, duration, pe, exits):
    return {"scenario": scenario, "category": "translation", "method": method,
            "estimator": "filtered", "split": "dev", "attempt": 0, "seed": 0,
            "wall_time_s": 1.0, "error": "", "success": success, "settled": success,
            "duration_s": duration if success else None, "position_error_mm": pe,
            "overshoot_oscillation": exits}


def _experiments(tmp_path, split="dev"):
    """A bench record (dct 2/2 with Dur. 2 and 4 s, PE 1 and 3 mm; pbvs 1/2) and a record
    with notes only."""
    root = tmp_path / "experiments"
    bench = root / "two-methods-dev"
    bench.mkdir(parents=True)
    (bench / "README.md").write_text(README.format(split=split))
    write_results_csv(bench / "results.csv", [
        _trial("dct", "a", True, 2.0, 1.0, 0), _trial("dct", "b", True, 4.0, 3.0, 1),
        _trial("pbvs", "a", True, 5.0, 2.0, 2), _trial("pbvs", "b", False, None, 9.0, 3),
    ])
    notes = root / "a-timing"
    notes.mkdir()
    (notes / "README.md").write_text(
        README.format(split="none").replace("# Two methods", "# A timing")
        .replace("**Question.**", "> **Out of date: do not cite.**\n\n**Question.**"))
    (notes / "timing.txt").write_text("tick 6.9 ms\n")
    return root


def test_the_pages_show_each_record_and_tables_computed_from_its_rows(tmp_path):
    files = report_files(_experiments(tmp_path), n_boot=200)
    assert set(files) == {"index.md", "a-timing.md", "two-methods-dev.md",
                          "two-methods-dev/sr-duration.png"}
    page = files["two-methods-dev.md"]
    assert page.startswith("# Two methods on two scenarios")
    # Dur. 3.0 ± sd(2, 4) = 1.4, PE 2.0 ± 1.4, SR 100, OS/OC 0.5; pbvs: 5.0 ± 0.0, SR 50,
    # OS/OC 2.5; the trials both succeeded: scenario a only (dct 2.0, pbvs 5.0).
    assert "| dct | ours | 2 | 2 | 3.0 ± 1.4 | 2.0 ± 1.4 | 100 | 0.5 | 2.0 ± 0.0 |" in page
    assert "| pbvs | pose servoing | 2 | 2 | 5.0 ± 0.0 | 2.0 ± 0.0 | 50 | 2.5 | 5.0 ± 0.0 |" in page
    assert "| translation | 100 (2/2) | 50 (1/2) |" in page
    assert "Split: **dev**" in page and "\n## Against dct" not in page
    assert "#### Against dct (paired by trial)" in page
    assert "](two-methods-dev/sr-duration.png)" in page
    assert files["two-methods-dev/sr-duration.png"].startswith(b"\x89PNG")
    assert "tick 6.9 ms" in files["a-timing.md"]
    index = files["index.md"]
    assert "| [a-timing](a-timing.md) | none | **out of date, do not cite** |" in index
    assert "| [two-methods-dev](two-methods-dev.md) | dev | current |" in index


def test_the_command_writes_the_pages_and_a_cache_gives_the_same(tmp_path, capsys):
    root = _experiments(tmp_path)
    out = tmp_path / "report"
    assert main(["results", "report", "--experiments", str(root), "--out", str(out)]) == 0
    assert (out / "index.md").is_file() and (out / "two-methods-dev/sr-duration.png").is_file()
    assert "wrote 3 pages and 1 figures" in capsys.readouterr().out
    cache = tmp_path / "cache"
    first = report_files(root, n_boot=200, cache_dir=cache)
    assert report_files(root, n_boot=200, cache_dir=cache) == first
    assert len(list(cache.iterdir())) == 2


@pytest.mark.parametrize("break_it, names, says", [
    (lambda r: (r / "two-methods-dev/README.md").write_text(
        README.format(split="dev").replace("**Decision.** None.\n", "")),
     "two-methods-dev/README.md", "no paragraph starting **Decision.**"),
    (lambda r: (r / "a-timing/README.md").unlink(), "a-timing/README.md", "not found"),
    (lambda r: (r / "a-timing/README.md").write_text(
        README.format(split="the usual seeds")), "a-timing/README.md",
     "must start with one of dev, test, none"),
    (lambda r: (r / "two-methods-dev/results.csv").write_text("method,success\ndct,True\n"),
     "two-methods-dev/results.csv", "no column scenario, category, attempt"),
    (lambda r: (r / "two-methods-dev/README.md").write_text(README.format(split="test")),
     "two-methods-dev/results.csv", "a trial of the dev split"),
])
def test_a_malformed_record_is_an_error_naming_its_file(tmp_path, capsys, break_it, names,
                                                         says):
    root = _experiments(tmp_path)
    break_it(root)
    with pytest.raises(RecordError) as error:
        report_files(root, n_boot=200)
    assert names in str(error.value) and says in str(error.value)
    assert main(["results", "report", "--experiments", str(root),
                 "--out", str(tmp_path / "out")]) == 2
    assert names in capsys.readouterr().err


def test_every_committed_record_states_its_six_parts():
    records = read_records(REPO / "experiments")
    assert len(records) >= 20
    assert all(r.split in ("dev", "test", "none") for r in records)
    assert [r.id for r in records if r.id.startswith("table1-") and r.split == "dev"] and all(
        r.out_of_date for r in records if r.id.startswith("table1-") and r.split == "dev")
