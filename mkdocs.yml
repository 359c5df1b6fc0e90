# The documentation site: `pip install -e ".[docs]" && mkdocs serve` (or `mkdocs build
# --strict`, as .ci/run does: any warning fails the build).
# MkDocs with Material, mkdocstrings and mkdocs-jupyter rather than Sphinx with MyST: the pages
# are plain Markdown like the README they came from, the Python API comes from the docstrings
# as they are written (mkdocstrings reads them statically, without importing Drake), and the
# tutorial notebook is rendered as a page.
site_name: dct-drake
site_description: >-
  Constrained servo tracking of moving targets on Drake: a reference implementation of
  "Robotic Servo Tracking of Moving Targets with Dynamic Imitation Constraints".
docs_dir: docs
exclude_docs: |
  hooks/
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

nav:
  - Home: index.md
  - Commands: commands.md
  - Concepts: concepts.md
  - Methods: methods.md
  - Perception: perception.md
  - Rendered perception: rendered-perception.md
  - Safety: safety.md
  - Moving obstacles: moving-obstacles.md
  - The fault matrix: fault-matrix.md
  - Metrics: metrics.md
  - Scenarios and input ranges: scenarios.md
  - Sweeps and clusters: sweeps.md
  - Extending: extending.md
  - Hardware (LCM): hardware.md
  - Results: results.md
  - Modelling choices: modelling.md
  - Code layout: layout.md
  - Tutorial notebook: notebooks/dct_tracking.ipynb
  - Reference:
      - Input ranges: reference/input-ranges.md
      - Shipped scenarios: reference/scenarios.md
      - Methods registry: reference/methods.md
      - Command line: reference/commands.md
  - Python API:
      - Station: api/station.md
      - Diagram: api/diagram.md
      - Methods registry: api/methods.md
      - Goal estimation: api/goal-estimation.md
      - Sweep statistics: api/statistics.md

extra_css:
  - stylesheets/extra.css

hooks:
  - docs/hooks/generated_pages.py

plugins:
  - search
  - mkdocs-jupyter:
      include: ["*.ipynb"]
      # Executing the notebook runs simulated trials: too slow for every build. It is shown
      # with the outputs committed with it (the page says so); tests/test_notebook.py
      # executes it.
      execute: false
      ignore_h1_titles: true  # the nav's title, not the notebook's first heading
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_symbol_type_heading: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
