"""The documentation pages generated from the code (run by ``gen_pages.py`` at build time).

Every function returns ``{path inside docs/: Markdown text}``; nothing here writes files,
so the tests call the same functions the build does:

* :func:`env_pages`: one page per ``annav/*`` id of the Gymnasium registry (after
  ``import annav_gym``), from its registration and its class docstring;
* :func:`reference_pages`: one ``:::`` (mkdocstrings) page per module of the packages
  :data:`API_PACKAGES`, found on disk, so new modules appear by themselves;
* :func:`scenario_page`: the frozen suites and their scenarios, from the registry;
* :func:`gallery_page`: the figures of ``docs/gallery/`` listed in its ``manifest.json``
  (written by ``python -m benchmarks.gallery``), or how to make them.
"""

from __future__ import annotations

import importlib
import inspect
import json
import re
import textwrap
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
DOCS = REPO / "docs"
API_PACKAGES = ("annav_gym", "agents", "benchmarks")
"""Packages of the API reference."""
ENV_PREFIX = "annav/"
GALLERY_DIR = DOCS / "gallery"
GALLERY_COMMAND = "python -m benchmarks.gallery --out docs/gallery"

_ROLE = re.compile(r":(?:class|func|data|meth|mod|attr|obj|exc):`(~?)([^`]+)`")
_LITERAL = re.compile(r"``(.+?)``")


def rst_to_markdown(text: str) -> str:
    """Turn the reST bits of a docstring (roles, ``literals``, ``::`` blocks) into Markdown."""
    text = _ROLE.sub(lambda m: f"`{m.group(2).rsplit('.', 1)[-1] if m.group(1) else m.group(2)}`",
                     text)  # fmt: skip
    text = _LITERAL.sub(r"`\1`", text)
    out: list[str] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.rstrip().endswith("::") and i + 1 < len(lines) and not lines[i + 1].strip():
            indent = line[: len(line) - len(line.lstrip())]
            out.append(line.rstrip()[:-1])  # "Example::" -> "Example:"
            j = i + 1
            block: list[str] = []
            while j < len(lines) and (
                not lines[j].strip() or _indent(lines[j]) > len(indent)
            ):  # the literal block: everything indented deeper than the "::" line
                block.append(lines[j])
                j += 1
            while block and not block[-1].strip():
                block.pop()
            while block and not block[0].strip():
                block.pop(0)
            code = textwrap.dedent("\n".join(block)).splitlines()
            fenced = ["```", *code, "```"]
            out += ["", *[(indent + c if c else c) for c in fenced], ""]
            i = j
            continue
        out.append(line)
        i += 1
    return "\n".join(out)


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def env_ids() -> list[str]:
    """Every ``annav/*`` id registered by ``annav_gym``, sorted."""
    import gymnasium as gym

    import annav_gym  # noqa: F401  (registers the ids)

    return sorted(i for i in gym.registry if i.startswith(ENV_PREFIX))


def env_page_path(env_id: str) -> str:
    """The page of ``env_id`` inside docs/ (``envs/Tracking-v0.md``)."""
    return f"envs/{env_id.removeprefix(ENV_PREFIX)}.md"


def _entry_class(entry_point: Any) -> Any:
    if isinstance(entry_point, str):
        module, _, name = entry_point.partition(":")
        return getattr(importlib.import_module(module), name)
    return entry_point


def _summary(doc: str) -> str:
    return rst_to_markdown(doc.strip().splitlines()[0]) if doc.strip() else ""


def env_pages() -> dict[str, str]:
    """``envs/index.md``, ``envs/SUMMARY.md`` and one page per registered id."""
    import gymnasium as gym

    pages: dict[str, str] = {}
    rows = ["| id | class | what |", "|---|---|---|"]
    nav = ["* [Overview](index.md)"]
    for env_id in env_ids():
        spec = gym.spec(env_id)
        cls = _entry_class(spec.entry_point)
        qual = f"{cls.__module__}.{cls.__qualname__}"
        doc = inspect.cleandoc(cls.__doc__ or "")
        page = env_page_path(env_id)
        name = page.removeprefix("envs/")
        rows.append(f"| [`{env_id}`]({name}) | `{qual}` | {_summary(doc)} |")
        nav.append(f"* [{env_id}]({name})")
        pages[page] = _env_page(env_id, spec, qual, doc)
    pages["envs/index.md"] = "\n".join([
        "# Environments",
        "",
        "Every `annav/*` id that `import annav_gym` registers with Gymnasium. These pages "
        "are generated at build time from the registry and from each class docstring "
        "(`docs/_scripts/pages.py`): a new id gets its page by itself.",
        "",
        *rows,
        "",
    ])  # fmt: skip
    pages["envs/SUMMARY.md"] = "\n".join(nav) + "\n"
    return pages


def _env_page(env_id: str, spec: Any, qual: str, doc: str) -> str:
    vector = spec.vector_entry_point
    vector = vector if isinstance(vector, str) or vector is None else _qualname(vector)
    entry = spec.entry_point if isinstance(spec.entry_point, str) else _qualname(spec.entry_point)
    body = rst_to_markdown(doc)
    lead, _, rest = body.partition("\n")
    lines = [
        f"# `{env_id}`",
        "",
        lead,
        "",
        "```python",
        "import gymnasium as gym",
        "",
        f'env = gym.make("annav_gym:{env_id}")',
        "```",
        "",
        "| registration | value |",
        "|---|---|",
        f"| entry point | `{entry}` |",
        f"| vector entry point | `{vector}` |" if vector else "| vector entry point | none |",
        f"| max_episode_steps | {spec.max_episode_steps} |",
        f"| kwargs | `{dict(spec.kwargs)!r}` |",
        *_space_rows(env_id),
        "",
        f"The rest of this page is the docstring of `{qual}`.",
        "",
        _shift_headings(rest.strip()),
        "",
    ]
    return "\n".join(lines)


def _space_rows(env_id: str) -> list[str]:
    """The spaces of a made env (so every page shows what ``gym.make`` really gives)."""
    import gymnasium as gym

    env = gym.make(env_id)
    try:
        return [f"| observation_space | {_space(env.observation_space)} |",
                f"| action_space | {_space(env.action_space)} |"]  # fmt: skip
    finally:
        env.close()


def _space(space: Any) -> str:
    """One table cell for a space: a Box by shape, dtype and bounds (scalar if uniform)."""
    import numpy as np

    if type(space).__name__ != "Box":
        return f"`{space!r}`".replace("\n", " ")

    def bound(b: Any) -> str:
        return f"{float(b.flat[0]):g}" if np.all(b == b.flat[0]) else "per entry"

    return (f"`Box(shape={space.shape}, dtype={space.dtype})`, low {bound(space.low)}, "
            f"high {bound(space.high)}")  # fmt: skip


def _qualname(obj: Any) -> str:
    return f"{obj.__module__}.{obj.__qualname__}"


def _shift_headings(text: str) -> str:
    """Make the docstring's headings sub-headings of the page title (``#`` -> ``##``)."""
    return re.sub(r"^(#+) ", lambda m: ("#" if len(m.group(1)) == 1 else "") + m.group(0),
                  text, flags=re.M)  # fmt: skip


def api_modules() -> list[str]:
    """Public modules of :data:`API_PACKAGES` found on disk (no ``_private``, no ``__main__``)."""
    names: list[str] = []
    for pkg in API_PACKAGES:
        for path in sorted((REPO / pkg).rglob("*.py")):
            parts = list(path.relative_to(REPO).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            if any(p.startswith("_") for p in parts):
                continue
            if not (path.parent / "__init__.py").exists():
                continue
            names.append(".".join(parts))
    return sorted(names)


def reference_pages() -> dict[str, str]:
    """``reference/<module path>.md`` with a ``:::`` directive each, and its SUMMARY.md."""
    pages: dict[str, str] = {}
    nav: list[str] = []
    for mod in api_modules():
        parts = mod.split(".")
        is_pkg = (REPO.joinpath(*parts) / "__init__.py").exists()
        rel = "/".join(parts) + ("/index.md" if is_pkg else ".md")
        pages[f"reference/{rel}"] = f"::: {mod}\n"
        nav.append("    " * (len(parts) - 1) + f"* [{parts[-1] if len(parts) > 1 else mod}]({rel})")
    pages["reference/index.md"] = "\n".join([
        "# API reference",
        "",
        "Generated at build time from the docstrings of every public module of "
        + ", ".join(f"`{p}`" for p in API_PACKAGES)
        + " (mkdocstrings; `docs/_scripts/pages.py` finds the modules on disk).",
        "",
        *[f"* [`{p}`]({p}/index.md)" for p in API_PACKAGES],
        "",
    ])  # fmt: skip
    pages["reference/SUMMARY.md"] = "\n".join(["* [Overview](index.md)", *nav]) + "\n"
    return pages


def scenario_page() -> str:
    """The frozen suites, their splits and every scenario (``guide/scenarios.md``)."""
    from benchmarks import scenarios
    from benchmarks.suites import SUITES

    lines = [
        "# Scenarios and suites",
        "",
        "Generated at build time from `benchmarks.scenarios` (the list `annav-bench list` "
        "prints). A *scenario* fixes everything about an episode but the agent and the seed: "
        "the environment (a `TrackingConfig`: reference, robot, perturbations, start offset "
        "and its jitter; or a `NavigationConfig`: map difficulty, robot, perturbations), "
        "the episode length, the seed policy and any agent settings it "
        "prescribes. A *suite* is a frozen, versioned set of scenarios: changing one means a "
        "new suite, so published numbers stay comparable. Suite `v2` has a `tune` split "
        "(for model selection and tuning) and a `test` split (held out; the headline tables "
        "use it). Your own scenarios (`benchmarks.scenarios.register`, or "
        "`annav-bench run --scenario-file my.toml`) belong to the `user` suite.",
        "",
        "Select them with `--suite`, `--split`, `--scenarios` and `--tags`, e.g. "
        "`annav-bench run --suite v2 --split test --tags perturbed`.",
        "",
    ]
    for suite in SUITES:
        chosen = scenarios.all_scenarios(suite)
        splits = scenarios.splits(suite)
        count = ", ".join(
            f"{sum(p in s.tags for s in chosen)} in `{p}`" for p in splits
        )  # fmt: skip
        lines += [f"## Suite `{suite}`", "",
                  f"{len(chosen)} scenarios" + (f" ({count})." if count else "."), "",
                  "| scenario | description | tags | steps | reference or map | robot |",
                  "|---|---|---|---:|---|---|"]  # fmt: skip
        for s in chosen:
            if s.task == "navigation":  # a NavigationConfig: a map, not a reference
                traj = "custom map" if s.env.map is not None else f"{s.env.difficulty} maps"
            else:
                traj = s.env.trajectory if isinstance(s.env.trajectory, str) else "custom"
            robot = s.env.robot if isinstance(s.env.robot, str) else "custom"
            desc = s.description.replace("|", "\\|")
            lines.append(f"| `{s.name}` | {desc} | {', '.join(s.tags)} | {s.steps} | "
                         f"`{traj}` | `{robot}` |")  # fmt: skip
        lines.append("")
    return "\n".join(lines)


def gallery_page(gallery_dir: Path = GALLERY_DIR) -> str:
    """The gallery page: the generated figures if ``manifest.json`` lists them, else how to."""
    head = [
        "# Gallery",
        "",
        "Figures of a real benchmark run, made by one command (they are not committed: "
        "`docs/gallery/` is ignored by git):",
        "",
        "```bash",
        f"{GALLERY_COMMAND}          # the gallery below",
        f"{GALLERY_COMMAND} --quick  # a smoke one, as CI builds it",
        "mkdocs serve                # then open the Gallery page",
        "```",
        "",
    ]
    manifest = gallery_dir / "manifest.json"
    if not manifest.is_file():
        return "\n".join([*head, "!!! note", "    This build has no gallery: run the "
                          "command above, then build the site again.", ""])  # fmt: skip
    data = json.loads(manifest.read_text())
    body = [
        f"This build's gallery was made by `{data['command']}` "
        f"({data['episodes']} episodes: agents {', '.join(f'`{a}`' for a in data['agents'])}; "
        f"scenarios {', '.join(f'`{s}`' for s in data['scenarios'])}; seeds "
        f"{', '.join(str(k) for k in data['seeds'])}; {data['steps']} steps each) "
        f"with annav-gym {data['version']}.",
        "",
    ]
    for fig in data["figures"]:
        if (gallery_dir / fig["file"]).is_file():
            body += [f"## {fig['title']}", "", f"![{fig['title']}](gallery/{fig['file']})", "",
                     fig["caption"], ""]  # fmt: skip
    return "\n".join([*head, *body])


def all_pages() -> dict[str, str]:
    """Every generated page."""
    return {
        **env_pages(),
        **reference_pages(),
        "guide/scenarios.md": scenario_page(),
        "gallery.md": gallery_page(),
    }
