"""An MkDocs hook: pages show files that live elsewhere in the repository, as they are.

The benchmarks write their current results to ``benchmarks/results/NAME.md`` (and the
picture ``NAME.png``); ``demos/``, ``kb/`` and ``ros/`` document their formats in their own
``README.md``. So that the site shows what those files say today, not a copy, this hook

* adds every file of ``benchmarks/results/`` to the site under ``experiments/results/``:
  each result is a page of its own, its picture beside it;
* replaces a line ``<!-- results: list -->`` with a list of those results, each linked
  by its title, so the list is whatever the folder holds;
* replaces a line ``<!-- result: NAME -->`` with that result's text, its headings one
  level down and its pictures' paths made relative to the including page. A result
  that is not there (renamed, retired, not yet run) becomes a visible note naming the
  file, and the build goes on: the set of results changes as benchmarks come and go;
* replaces a line ``<!-- include: PATH -->`` (a path from the repository's top) with
  that file's text: its first ``# `` title dropped (the including page has its own),
  its ``## `` headings at level ``top`` (``<!-- include: PATH top=2 -->``; default 3),
  its pictures added to the site under ``repo/`` and their paths made relative to the
  page. A missing file stops the build with the page's name.

Loaded by ``mkdocs.yml`` (``hooks:``).
"""

from __future__ import annotations

import logging
import posixpath
import re
from pathlib import Path
from typing import Any

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File, Files

log = logging.getLogger("mkdocs.hooks.embed")

REPO = Path(__file__).resolve().parents[2]
RESULTS = REPO / "benchmarks" / "results"
RESULTS_URI = "experiments/results"  # where the results' pages and pictures go
REPO_URI = "repo"  # where pictures of included repository files go
_LIST = re.compile(r"^<!-- results: list -->[ \t]*$", re.M)
_RESULT = re.compile(r"^<!-- result: (?P<name>[\w.-]+) -->[ \t]*$", re.M)
_INCLUDE = re.compile(r"^<!-- include: (?P<path>[\w./-]+)(?: top=(?P<top>[2-5]))? -->[ \t]*$", re.M)
_IMAGE = re.compile(r"(?P<head>!\[[^\]]*\]\()(?P<path>[^)\s]+)(?P<tail>[^)]*\))")
_HEADING = re.compile(r"(?P<hashes>#{1,6}) ")


def results() -> list[Path]:
    """Return the result pages (``benchmarks/results/*.md``), sorted by name."""
    return sorted(RESULTS.glob("*.md")) if RESULTS.is_dir() else []


def title_of(path: Path) -> str:
    """Take a markdown file; return its first ``# `` heading (its file name if none)."""
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("# "):
            return line[2:].strip()
    return path.stem


def _local(path: str) -> bool:
    """Whether an image path is relative (not a URL, an absolute path or an anchor)."""
    return not re.match(r"[a-z][a-z0-9+.-]*:|/|#", path)


def _images(text: str) -> list[str]:
    return [m["path"] for m in _IMAGE.finditer(text) if _local(m["path"])]


def _shift(text: str, by: int, drop_title: bool) -> str:
    """Take markdown; return it with headings `by` levels down (outside code blocks) and,
    if `drop_title`, without its first ``# `` title."""
    out: list[str] = []
    fence = ""
    for line in text.splitlines():
        stripped = line.lstrip()
        if stripped.startswith(("```", "~~~")):
            mark = stripped[:3]
            fence = "" if fence == mark else (fence or mark)
        elif not fence and (m := _HEADING.match(line)):
            if drop_title and len(m["hashes"]) == 1:
                drop_title = False
                continue
            line = "#" * min(6, len(m["hashes"]) + by) + line[len(m["hashes"]) :]
        out.append(line)
    return "\n".join(out)


def _relink(text: str, source_uri: str, page_uri: str) -> str:
    """Take markdown whose pictures are relative to `source_uri`'s folder in the site;
    return it with them relative to the page at `page_uri`."""
    src_dir = posixpath.dirname(source_uri)
    page_dir = posixpath.dirname(page_uri) or "."

    def one(m: re.Match[str]) -> str:
        if not _local(m["path"]):
            return m.group(0)
        target = posixpath.normpath(posixpath.join(src_dir, m["path"]))
        return f"{m['head']}{posixpath.relpath(target, page_dir)}{m['tail']}"

    return _IMAGE.sub(one, text)


def on_config(config: Any) -> Any:
    """Have ``mkdocs serve`` rebuild when a result changes, once the folder exists."""
    if RESULTS.is_dir() and str(RESULTS) not in config["watch"]:
        config["watch"].append(str(RESULTS))
    return config


def on_files(files: Files, config: Any) -> Files:
    """Add the benchmarks' results, and the pictures of included files, to the site."""
    wanted: dict[str, Path] = {}
    if RESULTS.is_dir():
        for path in sorted(RESULTS.iterdir()):
            if path.is_file() and path.suffix in {".md", ".png", ".svg", ".csv", ".json"}:
                wanted[f"{RESULTS_URI}/{path.name}"] = path
    for page in files.documentation_pages():
        for m in _INCLUDE.finditer(page.content_string):
            source = REPO / m["path"]
            if source.is_file():
                for image in _images(source.read_text(encoding="utf-8")):
                    rel = posixpath.normpath(posixpath.join(posixpath.dirname(m["path"]), image))
                    if (REPO / rel).is_file():
                        wanted[f"{REPO_URI}/{rel}"] = REPO / rel
    for uri, path in wanted.items():
        if files.get_file_from_path(uri) is None:
            files.append(File.generated(config, uri, abs_src_path=str(path)))
    return files


def _result(name: str, page_uri: str) -> str:
    path = RESULTS / f"{name}.md"
    if not path.is_file():
        log.info("no current result %s for %s", path.name, page_uri)
        listing = posixpath.relpath("experiments/results.md", posixpath.dirname(page_uri) or ".")
        return (
            f'!!! note "No current result"\n    `benchmarks/results/{name}.md` is not there: '
            f"its benchmark has not written it yet ([the results there are]({listing}))."
        )
    text = _shift(path.read_text(encoding="utf-8"), 1, drop_title=False)
    return _relink(text, f"{RESULTS_URI}/{path.name}", page_uri)


def _include(rel: str, top: int, page_uri: str) -> str:
    path = REPO / rel
    if not path.is_file():
        raise PluginError(f"{page_uri}: <!-- include: {rel} -->: no such file {path}")
    text = _shift(path.read_text(encoding="utf-8"), top - 2, drop_title=True)
    return _relink(text, f"{REPO_URI}/{rel}", page_uri)


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    """Fill a page's ``results: list``, ``result: NAME`` and ``include: PATH`` lines."""
    uri = page.file.src_uri
    if _LIST.search(markdown):
        here = posixpath.dirname(uri) or "."
        items = [
            f"- [{title_of(p)}]({posixpath.relpath(f'{RESULTS_URI}/{p.name}', here)})"
            f" — `benchmarks/results/{p.name}`"
            for p in results()
        ] or ["*(benchmarks/results/ holds no result yet)*"]
        markdown = _LIST.sub(lambda _: "\n".join(items), markdown)
    markdown = _RESULT.sub(lambda m: _result(m["name"], uri), markdown)
    return _INCLUDE.sub(lambda m: _include(m["path"], int(m["top"] or 3), uri), markdown)
