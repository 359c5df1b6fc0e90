"""MkDocs hook: the generated reference pages and the repository files the site shows.

``on_files`` adds the pages of ``dct_drake.reference.PAGES`` (written from the code at every
build, never committed) and the files outside ``docs/`` that pages link to (the notebook, the
committed result figures). It runs before mkdocs-jupyter's ``on_files`` (priority 100), so
the notebook added here is rendered as a notebook. ``on_page_content`` puts a note on the
notebook's page: the site shows it without outputs, since executing it runs trials.
"""

from pathlib import Path

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File

REPO = Path(__file__).resolve().parents[2]

REPOSITORY_FILES = (
    "notebooks/dct_tracking.ipynb",
    "benchmarks/results/faults/success_vs_fault.png",
    "benchmarks/results/scaling/bench_scaling.png",
)
"""Files outside ``docs/`` that the site shows, at the same paths relative to the site."""

NOTEBOOK = "notebooks/dct_tracking.ipynb"
NOTEBOOK_NOTE = (
    '<div class="admonition note"><p class="admonition-title">Shown without outputs</p>'
    "<p>The site renders this notebook without executing it (executing it runs simulated "
    "trials, too slow for every documentation build), and the repository keeps it without "
    "outputs, which would go stale. To see its plots, run it: <code>pip install -e "
    "\".[test]\" notebook &amp;&amp; jupyter notebook notebooks/dct_tracking.ipynb</code> "
    "(<code>DCT_NOTEBOOK_SHORT=1</code> shortens the trial to 2 s).</p></div>"
)


@event_priority(100)
def on_files(files, config):
    from dct_drake.reference import PAGES

    for path, make in PAGES.items():
        files.append(File.generated(config, path, content=make()))
    for path in REPOSITORY_FILES:
        if not (REPO / path).is_file():
            raise FileNotFoundError(f"docs/hooks/generated_pages.py: {path} is not in the "
                                    "repository; update REPOSITORY_FILES")
        files.append(File(path, src_dir=str(REPO), dest_dir=config["site_dir"],
                          use_directory_urls=config["use_directory_urls"]))
    return files


def on_page_content(html, page, config, files):
    if page.file.src_uri == NOTEBOOK:
        return NOTEBOOK_NOTE + html
    return html
