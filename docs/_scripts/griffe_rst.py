"""Griffe extension of the API reference: the docstrings' reST bits rendered as Markdown.

The code's docstrings are Google style with reST inline markup (``:class:`X```, double
backquotes, ``::`` literal blocks), which mkdocstrings would show verbatim. This
extension rewrites every docstring with :func:`pages.rst_to_markdown` before it is
parsed (roles become code spans, not links, so no reference can break the strict build).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import griffe

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pages import rst_to_markdown  # noqa: E402


class RstToMarkdown(griffe.Extension):
    """Rewrite each object's docstring (:func:`pages.rst_to_markdown`)."""

    def on_instance(self, *, obj: Any, **kwargs: Any) -> None:
        """Called by griffe for every module, class, function and attribute it loads."""
        if obj.docstring is not None:
            obj.docstring.value = rst_to_markdown(obj.docstring.value)
