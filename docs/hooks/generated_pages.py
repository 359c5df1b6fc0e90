"""MkDocs hook: the generated reference and results pages and the repository files the site
shows.

``on_files`` adds the pages of ``dct_drake.reference.PAGES`` and the results pages of
``dct_drake.results.report`` (one per experiment record under ``experiments/``, with its
figures), all written at every build and never committed, and the files outside ``docs/``
that pages link to (the notebook). It runs before mkdocs-jupyter's ``on_files`` (priority
100), so the notebook added here is rendered as a notebook. ``on_config`` lists the records'
pages in the nav under Results; ``on_page_markdown`` puts the table of records into
``results.md`` where it says ``RECORDS_MARKER``. The records' tables are cached under
``.cache/results-report/`` (keyed by the record's files and the code), so only a changed
record's tables are computed again. ``on_page_content`` puts a note on the
notebook's page: the site shows its committed outputs, since executing it runs trials.
"""

from pathlib import Path

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File

REPO = Path(__file__).resolve().parents[2]

REPOSITORY_FILES = ("notebooks/dct_tracking.ipynb",)
"""Files outside ``docs/`` that the site shows, at the same paths relative to the site."""

EXPERIMENTS = REPO / "experiments"
RESULTS_DIR = "results"
"""Where the results pages go in the site: ``results/<record id>.md``."""
RESULTS_PAGE = "results.md"
RECORDS_MARKER = "<!-- experiment records -->"
REPORT_CACHE = REPO / ".cache" / "results-report"

NOTEBOOK = "notebooks/dct_tracking.ipynb"
NOTEBOOK_NOTE = (
    '<div class="admonition note"><p class="admonition-title">Outputs of one run</p>'
    "<p>The site shows the outputs committed with the notebook, from one full run (executing "
    "it runs simulated trials, too slow for every documentation build; the timings are that "
    "machine's). To run it yourself: <code>pip install -e \".[test]\" notebook &amp;&amp; "
    "jupyter notebook notebooks/dct_tracking.ipynb</code> (<code>DCT_NOTEBOOK_SHORT=1</code> "
    "shortens the trial to 2 s); to refresh the committed outputs, <code>jupyter nbconvert "
    "--to notebook --execute --inplace dct_tracking.ipynb</code> in <code>notebooks/</code>.</p>"
    "</div>"
)


def on_config(config):
    from dct_drake.results.report import read_records

    pages = [{"Overview": RESULTS_PAGE}] + [
        {record.id: f"{RESULTS_DIR}/{record.id}.md"} for record in read_records(EXPERIMENTS)]
    for i, item in enumerate(config["nav"]):
        if isinstance(item, dict) and item.get("Results") == RESULTS_PAGE:
            config["nav"][i] = {"Results": pages}
            return config
    raise ValueError(f"docs/hooks/generated_pages.py: mkdocs.yml's nav has no "
                     f"'Results: {RESULTS_PAGE}' to list the experiment records under")


@event_priority(100)
def on_files(files, config):
    from dct_drake.reference import PAGES
    from dct_drake.results.report import report_files

    for path, make in PAGES.items():
        files.append(File.generated(config, path, content=make()))
    for path, content in report_files(EXPERIMENTS, cache_dir=REPORT_CACHE).items():
        if path != "index.md":
            files.append(File.generated(config, f"{RESULTS_DIR}/{path}", content=content))
    for path in REPOSITORY_FILES:
        if not (REPO / path).is_file():
            raise FileNotFoundError(f"docs/hooks/generated_pages.py: {path} is not in the "
                                    "repository; update REPOSITORY_FILES")
        files.append(File(path, src_dir=str(REPO), dest_dir=config["site_dir"],
                          use_directory_urls=config["use_directory_urls"]))
    return files


def on_page_markdown(markdown, page, config, files):
    if page.file.src_uri != RESULTS_PAGE:
        return markdown
    from dct_drake.results.report import read_records, records_table

    if RECORDS_MARKER not in markdown:
        raise ValueError(f"docs/{RESULTS_PAGE}: no {RECORDS_MARKER} line for the table of "
                         "experiment records")
    table = "\n".join(records_table(read_records(EXPERIMENTS), link_prefix=f"{RESULTS_DIR}/"))
    return markdown.replace(RECORDS_MARKER, table)


def on_page_content(html, page, config, files):
    if page.file.src_uri == NOTEBOOK:
        return NOTEBOOK_NOTE + html
    return html
