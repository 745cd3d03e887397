"""mkdocs-gen-files script: write the pages of :mod:`pages` into the build (not into docs/)."""

import sys
from pathlib import Path

import mkdocs_gen_files

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pages import all_pages  # noqa: E402

for path, text in all_pages().items():
    with mkdocs_gen_files.open(path, "w") as f:
        f.write(text)
