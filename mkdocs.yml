# The documentation site: `mkdocs serve` (live preview), `mkdocs build --strict` (CI).
# Pages under envs/, reference/, guide/scenarios.md and gallery.md are generated at build
# time by docs/_scripts/gen_pages.py from the code; docs/_scripts/hooks.py copies MathJax
# from the installed django-static-mathjax package into the site (no CDN, no network).
# Why MkDocs + Material rather than Sphinx: the sources (README.md, docs/*.md) are already
# Markdown and are rendered as they are, README sections are included by pymdownx.snippets
# instead of copied; mkdocstrings reads the Google docstrings statically (griffe parses the
# sources: no module is imported for the API reference; only the env and scenario pages
# import annav_gym and benchmarks.scenarios); --strict fails on broken links and anchors;
# the whole build takes about 10 s here.
site_name: annav-gym
site_description: >-
  A reference benchmark for learning-based and adaptive control of wheeled mobile robots.
docs_dir: docs
site_dir: site
use_directory_urls: true
strict: true

exclude_docs: |
  /_scripts/
  /gallery/manifest.json

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  font: false  # no remote fonts: the system's
  features:
    - content.code.copy
    - navigation.sections
    - navigation.indexes
    - toc.follow
  palette:
    - scheme: default
      primary: indigo

hooks:
  - docs/_scripts/hooks.py

plugins:
  - search
  - gen-files:
      scripts:
        - docs/_scripts/gen_pages.py
  - literate-nav:
      nav_file: SUMMARY.md
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/_scripts/griffe_rst.py:RstToMarkdown
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 1
            show_submodules: false

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - footnotes
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

extra_javascript:
  - assets/javascripts/mathjax-config.js
  - assets/mathjax/tex-chtml.js

nav:
  - Home: index.md
  - Environments: envs/
  - Physics: physics.md
  - The paper's controller:
      - Equations and deviations: controller.md
      - Feed-forward learning dynamics: neural_ff.md
  - Benchmark guide:
      - Running the benchmark: guide/benchmark.md
      - Scenarios and suites: guide/scenarios.md
      - Metrics: metrics.md
      - Reports and statistics: guide/reports.md
      - Robustness: guide/robustness.md
      - Navigation: guide/navigation.md
      - Benchmark your own controller: guide/own-controller.md
      - Training: guide/training.md
      - Performance: guide/performance.md
  - Gallery: gallery.md
  - API reference: reference/
