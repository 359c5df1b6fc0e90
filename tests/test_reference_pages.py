"""The documentation's generated reference pages hold every row of what they document, the
site's hook writes them, and the README's links lead to files that exist."""

import argparse
from pathlib import Path
import re

import pytest

from dct_drake import reference
from dct_drake.cli import _make_parser
from dct_drake.demos import DEMO_RANGES
from dct_drake.faults import FAULTS_RANGES
from dct_drake.methods.registry import BUILTIN_METHODS
from dct_drake.scenario import (
    FAULT_RANGES,
    OBSTACLE_RANGES,
    PERCEPTION_RANGES,
    SCENARIO_RANGES,
    SEGMENT_RANGES,
)
from dct_drake.validation import leaf_rows
from dct_drake.verify_arguments import VERIFY_RANGES

REPO = Path(__file__).resolve().parent.parent


def _table_rows(page):
    return [line for line in page.splitlines() if line.startswith("| `")]


def test_the_input_ranges_page_has_every_checked_row():
    page = reference.input_ranges_page()
    rows = _table_rows(page)
    sections = [("", SCENARIO_RANGES), ("perception.", PERCEPTION_RANGES),
                ("perception.faults[].", FAULT_RANGES), ("obstacles[].", OBSTACLE_RANGES),
                ("demonstration CSV: ", DEMO_RANGES), ("faults --", FAULTS_RANGES)]
    sections += [(f"target.motion[].{cls.__name__}.", table)
                 for cls, table in SEGMENT_RANGES.items()]
    expected = 0
    for prefix, table in sections:
        for row in table:
            # The row's own markdown (a section's: one line per row of its component's
            # table), except `method`, whose choices are the registry's.
            if row.field != "method":
                for line in row.markdown_row(prefix).splitlines():
                    assert line in page, (prefix, row.field, line)
        expected += len(list(leaf_rows(table)))
    expected += len(list(leaf_rows(VERIFY_RANGES)))
    assert "| `--eta-range` |" in page and "| `--goal-amplitude` |" in page
    for name in (spec.name for spec in BUILTIN_METHODS):
        assert f"`{name}`" in page.split("| `method` |")[1].split("\n")[0]
    assert len(rows) == expected + 13  # the flags written out in flag_ranges_table


def test_the_methods_page_has_every_builtin_method_as_one_row():
    page = reference.methods_page()
    rows = _table_rows(page)
    assert len(rows) == len(BUILTIN_METHODS)
    for spec, row in zip(BUILTIN_METHODS, rows):
        cells = [cell.strip() for cell in row.strip("|").split(" | ")]
        assert cells[0].split()[0] == f"`{spec.name}`"
        assert cells[1] == spec.category and cells[2] == f"`{spec.estimator}`"
        assert cells[4] == spec.description
    ablation = rows[[s.name for s in BUILTIN_METHODS].index("dct-no-feedforward")]
    assert "`{dct_tracker: {feedforward: false}}`" in ablation


def test_the_commands_page_has_every_command_and_argument():
    page = reference.commands_page()

    def walk(prefix, parser):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    assert f"`{prefix} {name}`" in page, name
                    walk(f"{prefix} {name}", sub)
            elif action.option_strings and not isinstance(
                    action, (argparse._HelpAction, argparse._VersionAction)):
                assert f"| `{', '.join(action.option_strings)}` |" in page, (prefix, action.dest)

    walk("dct-drake", _make_parser())
    assert "| `--split` | `dev`, `test` | `dev` |" in page  # bench's choices and default


def test_the_scenarios_page_lists_every_shipped_scenario_with_its_suites():
    page = reference.scenarios_page()
    files = sorted(p for p in (REPO / "scenarios").glob("*.yaml") if "_suite" not in p.stem)
    rows = _table_rows(page)
    assert len(rows) == len(files)
    mixed = next(row for row in rows if row.startswith("| `mixed_disturbance` |"))
    assert "| mixed | `paper_suite` | 12 |" in mixed


def test_the_site_hook_adds_the_generated_pages_and_the_repository_files(tmp_path,
                                                                          monkeypatch):
    pytest.importorskip("mkdocs")
    import functools
    import importlib.util

    from mkdocs.config import load_config
    from mkdocs.structure.files import Files

    from dct_drake.results import report

    spec = importlib.util.spec_from_file_location(
        "generated_pages", REPO / "docs" / "hooks" / "generated_pages.py")
    hook = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hook)
    # Every record's page is made (a record whose tables cannot be computed fails here), with
    # 200 bootstrap resamples instead of the build's 10000 (which pages there are is under
    # test, not their intervals; test_results_report checks the pages' content) and cached
    # in tmp_path, not in the repository's .cache/, where the build's own pages stay.
    monkeypatch.setattr(report, "report_files", functools.partial(report.report_files,
                                                                  n_boot=200))
    # Nor their figures (drawing them was half of this test's time): a PNG signature stands in.
    monkeypatch.setattr(report, "sr_duration_figure", lambda rows, title: b"\x89PNG\r\n")
    config = load_config(str(REPO / "mkdocs.yml"), site_dir=str(tmp_path / "site"))
    (loaded,) = config["hooks"].values()  # mkdocs's own import of the hook
    monkeypatch.setattr(loaded, "REPORT_CACHE", tmp_path / "results-report")
    config = config.plugins.on_config(config)
    files = config.plugins.on_files(Files([]), config=config)  # every plugin's, as a build
    by_uri = {f.src_uri: f for f in files}
    for path, make in reference.PAGES.items():
        assert by_uri[path].content_string == make()
    for path in hook.REPOSITORY_FILES:
        assert Path(by_uri[path].abs_src_path) == REPO / path
    # Added before mkdocs-jupyter's on_files, so the notebook is rendered as one.
    assert type(by_uri[hook.NOTEBOOK]).__name__ == "NotebookFile"
    # A results page per experiment record, listed under Results in the navigation.
    records = sorted(p.name for p in (REPO / "experiments").iterdir() if p.is_dir())
    assert all(f"results/{r}.md" in by_uri for r in records)
    results_nav = next(item["Results"] for item in config["nav"]
                       if isinstance(item, dict) and "Results" in item)
    assert [next(iter(entry.values())) for entry in results_nav[1:]] == [
        f"results/{r}.md" for r in records]
    # Every page of the site's navigation exists, written or generated.
    nav = re.findall(r":\s+(\S+\.(?:md|ipynb))\s*$", (REPO / "mkdocs.yml").read_text(), re.M)
    assert nav and all(p in by_uri or (REPO / "docs" / p).is_file() for p in nav), nav


def test_the_readme_links_lead_to_files_that_exist():
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    local = [link for link in links if "://" not in link]
    assert any(link.startswith("docs/") for link in local)
    for link in local:
        assert (REPO / link.split("#")[0]).exists(), link


def test_the_readme_tables_are_the_test_records_headline_tables():
    """The README's two results tables say what the record's generated ``headline.md`` files
    say (``dct-drake results tables RESULTS --headline``), row for row: the first the
    learned-keypoint profile's, the second the marker profile's."""
    records = [REPO / "experiments" / "table1-drake-test" / profile / "headline.md"
               for profile in ("learned_keypoints", "marker")]

    def tables(text, *, readme):
        found, current = [], None
        for line in text.splitlines():
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not line.startswith("|") or len(cells) != 7:
                current = None
                continue
            if cells[0] == "Method":
                current = {}
                found.append(current)
            elif current is not None and not cells[0].startswith("---"):
                current[cells[0].split("`")[1] if readme else cells[0]] = cells[1:]
        return found

    readme = tables((REPO / "README.md").read_text(), readme=True)
    assert len(readme) == len(records)
    for table, record in zip(readme, records):
        (generated,) = tables(record.read_text(), readme=False)
        assert table and set(table) <= set(generated), record
        for method, cells in table.items():
            assert cells == generated[method], (record, method)
