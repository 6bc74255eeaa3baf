"""The built docs site (issue 29): the references match the code, every internal link resolves,
and a newcomer reaches the three jobs from the front page in at most three clicks.

They read the HTML that ``sphinx-build -W --keep-going -b html docs docs/_build/html`` wrote
(``BCAST_DOCS_HTML`` names another folder).  Without a build they are skipped, unless
``BCAST_DOCS_REQUIRED=1`` (``.ci/run`` sets it after building), where a missing build fails.
"""
import html
import os
import re
import subprocess
import sys
from collections import deque
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

ROOT = Path(__file__).resolve().parents[1]
SITE = Path(os.environ.get("BCAST_DOCS_HTML", ROOT / "docs" / "_build" / "html"))
#: What a newcomer looks for, and the page that answers it.
JOBS = {"check their own task": "tutorials/check-your-task.html", "gate CI": "tutorials/ci-gate.html",
        "reproduce the paper": "tutorials/reproduce.html"}
HELP_COLUMNS = 80  # docs/_ext/bcast_docs.py renders the CLI reference at this width


class Page(HTMLParser):
    """The ids, the links and the <pre> blocks (by the id of the section holding them) of one page."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids, self.links, self.pre = set(), [], {}
        self._sections, self._in_pre, self._text = [], 0, []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if attrs.get("id"):
            self.ids.add(attrs["id"])
        if tag == "a" and attrs.get("href") is not None:
            self.links.append(attrs["href"])
        if tag == "section":
            self._sections.append(attrs.get("id"))
        if tag == "pre":
            self._in_pre += 1
            self._text = []

    def handle_endtag(self, tag):
        if tag == "section" and self._sections:
            self._sections.pop()
        if tag == "pre" and self._in_pre:
            self._in_pre -= 1
            self.pre.setdefault(self._sections[-1] if self._sections else None, "".join(self._text))

    def handle_data(self, data):
        if self._in_pre:
            self._text.append(data)


def parse(path: Path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def internal_targets(site: Path, page_path: Path, href: str):
    """(file, anchor) of an internal link, or None for an external one (http:, mailto:, ...)."""
    parts = urlsplit(href)
    if parts.scheme or parts.netloc:
        return None
    target = page_path if not parts.path else (page_path.parent / unquote(parts.path)).resolve()
    if target.is_dir():
        target = target / "index.html"
    return target, unquote(parts.fragment)


def broken_links(site: Path) -> list[str]:
    """Every internal link of the site whose file or anchor does not exist."""
    pages = {path.resolve(): parse(path) for path in site.rglob("*.html")}
    broken = []
    for path, page in pages.items():
        for href in page.links:
            found = internal_targets(site, path, href)
            if found is None:
                continue
            target, anchor = found
            if not target.exists():
                broken.append(f"{path.relative_to(site)}: {href} (no such file)")
            elif anchor and target.suffix == ".html" and anchor not in pages[target].ids:
                broken.append(f"{path.relative_to(site)}: {href} (no such anchor)")
    return broken


def clicks_from_front_page(site: Path, depth: int = 3) -> dict:
    """{page reached: clicks} for every page within ``depth`` clicks of index.html."""
    start = (site / "index.html").resolve()
    seen = {start: 0}
    queue = deque([start])
    while queue:
        path = queue.popleft()
        if seen[path] == depth:
            continue
        for href in parse(path).links:
            found = internal_targets(site, path, href)
            if found is None or found[0].suffix != ".html" or not found[0].exists() or found[0] in seen:
                continue
            seen[found[0]] = seen[path] + 1
            queue.append(found[0])
    return {path.relative_to(site.resolve()).as_posix(): clicks for path, clicks in seen.items()}


@pytest.fixture(scope="module")
def site():
    if not (SITE / "index.html").exists():
        if os.environ.get("BCAST_DOCS_REQUIRED") == "1":
            pytest.fail(f"no built docs at {SITE}: sphinx-build -W --keep-going -b html docs {SITE}")
        pytest.skip(f"the docs are not built ({SITE}); build them as the README says")
    return SITE


def test_the_cli_reference_is_what_each_verb_prints_for_help(site):
    from bcast.cli import SUBCOMMAND_MODULES
    import importlib

    page = parse(site / "reference" / "cli.html")
    env = {**os.environ, "COLUMNS": str(HELP_COLUMNS)}
    verbs = [importlib.import_module(name).NAME for name in SUBCOMMAND_MODULES]
    for verb in [None, *verbs]:
        argv = [verb, "--help"] if verb else ["--help"]
        printed = subprocess.run([sys.executable, "-m", "bcast", *argv], capture_output=True, text=True, env=env,
                                 timeout=120).stdout
        shown = page.pre.get(f"cli-{verb or 'bcast'}")
        assert shown is not None, f"the CLI reference has no section for bcast {verb or ''}"
        assert html.unescape(shown).rstrip("\n") == printed.rstrip("\n"), f"bcast {verb} --help differs"


def test_the_api_reference_lists_every_public_name(site):
    import bcast
    import bcast.testing

    ids = parse(site / "reference" / "api.html").ids
    names = [f"bcast.{name}" for name in bcast.__all__ if name != "__version__"]
    names += [f"bcast.testing.{name}" for name in bcast.testing.__all__]
    missing = [name for name in names if name not in ids]
    assert not missing, f"not in the API reference: {missing}"
    assert {"bcast.ConditionReport.require", "bcast.SimulationResult.plot", "bcast.SweepResult.rows"} <= ids


def test_every_internal_link_and_anchor_resolves(site):
    assert not broken_links(site)


def test_a_newcomer_reaches_each_job_within_three_clicks(site):
    reached = clicks_from_front_page(site)
    for job, page in JOBS.items():
        assert reached.get(page, 99) <= 3, f"how to {job} ({page}) is not within 3 clicks of the front page"


def test_every_gallery_example_drew_its_figures(site):
    examples = sorted((ROOT / "docs" / "examples").glob("plot_*.py"))
    assert examples
    for example in examples:
        page = site / "gallery" / f"{example.stem}.html"
        assert page.exists(), f"{example.name} has no gallery page"
        images = re.findall(r'<img[^>]+src="([^"]+\.png)"', page.read_text(encoding="utf-8"))
        assert images, f"{example.name} drew no figure"
        assert all((page.parent / src).exists() for src in images)


# ---------------------------------------------------------------- the checks can fail


def test_the_link_check_finds_a_broken_file_and_a_broken_anchor(tmp_path):
    (tmp_path / "index.html").write_text('<a href="a.html#here">a</a> <a href="gone.html">x</a> '
                                         '<a href="a.html#nowhere">y</a> <a href="https://example.org/z">z</a>')
    (tmp_path / "a.html").write_text('<section id="here"><p>a</p></section>')
    assert sorted(broken_links(tmp_path)) == ["index.html: a.html#nowhere (no such anchor)",
                                              "index.html: gone.html (no such file)"]


def test_the_click_count_stops_at_three(tmp_path):
    for name, link in (("index", "one"), ("one", "two"), ("two", "three"), ("three", "four"), ("four", "")):
        (tmp_path / f"{name}.html").write_text(f'<a href="{link}.html">next</a>' if link else "end")
    reached = clicks_from_front_page(tmp_path)
    assert reached == {"index.html": 0, "one.html": 1, "two.html": 2, "three.html": 3}
