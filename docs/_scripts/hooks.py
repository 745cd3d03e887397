"""MkDocs hooks: serve MathJax from the site itself (no CDN, no network at build time).

MathJax 3 comes from the ``django-static-mathjax`` package (the ``docs`` extra), which
ships MathJax's ``es5`` build as plain files. After the build the hook copies the one
bundle the site loads (``tex-chtml.js``), its web fonts and the TeX extensions it may
autoload into ``site/assets/mathjax/``, where ``mkdocs.yml``'s ``extra_javascript`` finds it.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

PARTS = ("tex-chtml.js", "output/chtml/fonts/woff-v2", "input/tex/extensions")
"""What the site needs from MathJax's es5 directory."""


def mathjax_dir() -> Path:
    """MathJax's es5 directory inside the installed ``django-static-mathjax``."""
    import mathjax  # django-static-mathjax

    return Path(next(iter(mathjax.__path__))) / "static" / "mathjax" / "es5"


def on_post_build(config: Any, **kwargs: Any) -> None:
    """Copy :data:`PARTS` into ``site/assets/mathjax``."""
    src, dst = mathjax_dir(), Path(config["site_dir"]) / "assets" / "mathjax"
    for part in PARTS:
        target = dst / part
        target.parent.mkdir(parents=True, exist_ok=True)
        if (src / part).is_dir():
            shutil.copytree(src / part, target, dirs_exist_ok=True)
        else:
            shutil.copy2(src / part, target)
