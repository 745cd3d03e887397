"""The documentation site is a contract too: its examples run, its pages exist, its links
resolve, and ``mkdocs build --strict`` passes without network (nothing remote referenced)."""

import html.parser
import importlib.util
import os
import pkgutil
import re
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote, urlsplit

import gymnasium as gym
import pytest

import annav_gym  # noqa: F401  (registers the ids)

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SOURCES = sorted(
    p
    for p in DOCS.rglob("*.md")
    if "_scripts" not in p.parts and "gallery" not in p.relative_to(DOCS).parts[:1]
)
BLOCKS = [
    (p, code) for p in SOURCES for code in re.findall(r"```python\n(.*?)```", p.read_text(), re.S)
]
_spec = importlib.util.spec_from_file_location("docs_pages", DOCS / "_scripts" / "pages.py")
pages = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(pages)


def test_docs_have_examples():
    assert len(BLOCKS) >= 2


@pytest.mark.parametrize(
    "code",
    [c for _, c in BLOCKS],
    ids=[f"{p.relative_to(DOCS)}:{i}" for i, (p, _) in enumerate(BLOCKS)],
)
def test_docs_example_runs(code, tmp_path):
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
    }
    result = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
        env=env,
    )
    assert result.returncode == 0, result.stderr


# ------------------------------------------------------------------ generated pages
def test_every_registered_env_id_has_a_page():
    ids = [i for i in gym.registry if i.startswith("annav/")]
    assert {"annav/Tracking-v0", "annav/TrackingRandom-v0"} <= set(ids)
    generated = pages.env_pages()
    for env_id in ids:
        page = generated[pages.env_page_path(env_id)]
        assert page.startswith(f"# `{env_id}`")
        for section in (
            "## Observation Space",
            "## Action Space",
            "## Rewards",
            "## Episode End",
            "## Arguments",
            "## Version History",
            "observation_space",
        ):
            assert section in page, (env_id, section)
        assert f"[`{env_id}`]" in generated["envs/index.md"]


def test_docstring_markup_becomes_markdown():
    text = pages.rst_to_markdown(
        "See :class:`~annav_gym.envs.TrackingConfig` and :func:`a.b`, ``x = 1``. Example::\n"
        "\n    y = 2\n    z = 3\n\nAfter."
    )
    assert text.splitlines() == [
        "See `TrackingConfig` and `a.b`, `x = 1`. Example:",
        "",
        "```",
        "y = 2",
        "z = 3",
        "```",
        "",
        "After.",
    ]


def test_literal_blocks_keep_their_section_indent():
    text = pages.rst_to_markdown("Args:\n    x: Like this::\n\n        f(x)\n\n    y: Next.")
    assert text.splitlines() == [
        "Args:",
        "    x: Like this:",
        "",
        "    ```",
        "    f(x)",
        "    ```",
        "",
        "    y: Next.",
    ]


def test_api_reference_covers_every_public_module():
    found = set()
    for pkg in pages.API_PACKAGES:
        mod = __import__(pkg)
        found.add(pkg)
        for info in pkgutil.walk_packages(mod.__path__, f"{pkg}."):
            if not any(part.startswith("_") for part in info.name.split(".")):
                found.add(info.name)
    assert set(pages.api_modules()) == found
    ref = pages.reference_pages()
    directives = {t.removeprefix("::: ").strip() for t in ref.values() if t.startswith(":::")}
    assert directives == found


def test_gallery_page_with_and_without_figures(tmp_path):
    assert "This build has no gallery" in pages.gallery_page(tmp_path)
    (tmp_path / "a.png").write_bytes(b"png")
    (tmp_path / "manifest.json").write_text(
        '{"command": "python -m benchmarks.gallery --quick", "version": "0", "agents": ["pid"],'
        ' "scenarios": ["s"], "seeds": [0], "steps": 5, "episodes": 1, "figures": ['
        '{"file": "a.png", "title": "A", "caption": "cap"},'
        '{"file": "gone.png", "title": "Gone", "caption": "x"}]}'
    )
    page = pages.gallery_page(tmp_path)
    assert "![A](gallery/a.png)" in page and "cap" in page
    assert "gone.png" not in page  # a listed figure that is missing is left out, not linked


# ------------------------------------------------------------------ links (sources)
_LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)")


def _slug(heading: str) -> str:
    text = re.sub(r"[`*]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return re.sub(r"[ ]+", "-", text.strip())


def _anchors(text: str) -> set[str]:
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    return {_slug(m) for m in re.findall(r"^#+ (.+)$", text, re.M)}


def test_internal_links_of_the_sources_resolve():
    generated = pages.all_pages()
    texts = {str(p.relative_to(DOCS)): p.read_text() for p in SOURCES}
    texts.update(generated)
    bad = []
    for name, text in texts.items():
        for target in _LINK.findall(re.sub(r"```.*?```", "", text, flags=re.S)):
            if urlsplit(target).scheme or target.startswith("mailto:"):
                continue
            path, _, anchor = target.partition("#")
            resolved = os.path.normpath(os.path.join(os.path.dirname(name), path)) if path else name
            if resolved not in texts:
                bad.append(f"{name}: {target} (no page {resolved})")
            elif anchor and anchor not in _anchors(texts[resolved]):
                bad.append(f"{name}: {target} (no heading #{anchor})")
    assert not bad, "\n".join(bad)


def test_readme_links_into_docs_resolve():
    readme = (ROOT / "README.md").read_text()
    for target in _LINK.findall(readme):
        if target.startswith("docs/"):
            assert (ROOT / target.partition("#")[0]).is_file(), target


# ------------------------------------------------------------------ the strict build
class _Refs(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.links, self.assets = [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "a" and a.get("href"):
            self.links.append(a["href"])
        for key in ("src", "href"):
            if tag in ("script", "img", "link", "iframe", "source") and a.get(key):
                self.assets.append(a[key])


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1", "DISABLE_MKDOCS_2_WARNING": "true"}
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert result.returncode == 0, result.stderr[-5000:]
    assert "WARNING" not in result.stderr, result.stderr[-5000:]
    return out


def test_strict_build_has_a_page_per_env_id_and_module(site):
    for env_id in (i for i in gym.registry if i.startswith("annav/")):
        page = pages.env_page_path(env_id).removeprefix("envs/").removesuffix(".md")
        assert (site / "envs" / page / "index.html").is_file(), env_id
    assert (site / "reference" / "agents" / "kanayama" / "index.html").is_file()
    assert (site / "assets" / "mathjax" / "tex-chtml.js").is_file()
    assert "lyapunov_paper_dot" in (site / "reference/agents/kanayama/index.html").read_text()


def test_built_site_references_nothing_remote_and_links_resolve(site):
    broken, remote = [], []
    for page in site.rglob("*.html"):
        refs = _Refs()
        refs.feed(page.read_text())
        for url in refs.assets:
            if urlsplit(url).scheme or url.startswith("//"):
                remote.append(f"{page.relative_to(site)}: {url}")
        for url in refs.links + refs.assets:
            parts = urlsplit(url)
            if parts.scheme or url.startswith(("//", "#", "mailto:")) or not parts.path:
                continue
            base = site if parts.path.startswith("/") else page.parent  # 404.html: absolute
            target = (base / unquote(parts.path).lstrip("/")).resolve()
            if target.is_dir():
                target = target / "index.html"
            if not target.exists():
                broken.append(f"{page.relative_to(site)}: {url}")
    assert not remote, "\n".join(remote[:20])
    assert not broken, "\n".join(sorted(set(broken))[:20])
