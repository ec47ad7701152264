"""The published book in a real browser: Debian's Chromium, driven by Playwright.

The book is built once per session (``built_book`` in conftest) and served on
127.0.0.1. Every request that would leave the site is refused and recorded.
For every page the test checks what a reader meets: no console error, no
failed or outside request, maths typeset, every image decoded, every internal
link and anchor resolving, every twin control changing the figure, no serious
or critical accessibility violation (axe-core), and it keeps a screenshot of
every page in the build folder (``_report/screenshots``) with a JSON report of
requests, weight, twins and violations per page (``_report/browser.json``).
"""

from __future__ import annotations

import functools
import http.server
import json
import re
import threading
import time
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest
from conftest import REQUIRE_ALL

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"]
# errors raised by the tools themselves, allowed by name (see the project's browser notes)
KNOWN_TOOL_ERRORS = (
    "Identifier 'THEBE_JS_URL' has already been declared",  # Jupyter Book 1.0.4, every page
    "Got invalid theme mode: . Resetting to auto.",
)  # pydata-sphinx-theme, before a mode is stored

import playwright.sync_api as playwright_api  # noqa: E402  (a dev dependency)

if not Path(CHROMIUM).exists():
    if REQUIRE_ALL:
        raise RuntimeError(f"Debian's Chromium is needed for the browser tests: {CHROMIUM} is missing (apt-get install chromium)")
    pytest.skip("Debian's chromium is not installed", allow_module_level=True)


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def site(built_book):
    html = built_book["html"]
    assert built_book["proc"].returncode == 0, built_book["log"][-3000:]
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(html)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield {"root": html, "src": built_book["src"], "base": f"http://127.0.0.1:{server.server_address[1]}/"}
    server.shutdown()


@pytest.fixture(scope="module")
def browser():
    with playwright_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def _pages(root: Path) -> list[str]:
    """Every page of the site but the redirect that stands in for index.html."""
    return sorted(p.name for p in root.glob("*.html") if 'http-equiv="Refresh"' not in p.read_text(encoding="utf-8")[:2000])


class PageVisit:
    """One page opened in a fresh context, with what it asked for and what it logged."""

    def __init__(self, browser, url: str, allowed_prefix: str, javascript: bool = True):
        self.context = browser.new_context(viewport={"width": 1200, "height": 900}, java_script_enabled=javascript)
        self.page = self.context.new_page()
        self.errors, self.external, self.failed, self.requests, self.bytes = [], [], [], [], 0

        def route(r):
            u = r.request.url
            if u.startswith(allowed_prefix) or u.startswith("data:") or u.startswith("file:"):
                r.continue_()
            else:
                self.external.append(u)
                r.abort()

        self.page.route("**/*", route)
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" and not any(k in m.text for k in KNOWN_TOOL_ERRORS) else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)) if not any(k in str(e) for k in KNOWN_TOOL_ERRORS) else None)
        self.page.on("requestfailed", lambda r: self.failed.append(f"{r.url} {r.failure}") if r.url.startswith(allowed_prefix) else None)
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.on("response", lambda r: self.failed.append(f"{r.url} {r.status}") if r.status >= 400 else None)
        self.page.on("response", self._count)
        self.page.goto(url, wait_until="load")
        if javascript:
            self.page.wait_for_function("() => !window.MathJax || (window.MathJax.startup && window.MathJax.startup.promise)", timeout=30_000)
            self.page.evaluate("() => window.MathJax && window.MathJax.startup ? window.MathJax.startup.promise : null")

    def _count(self, response):
        try:
            self.bytes += len(response.body())
        except Exception:  # redirects and aborted requests have no body
            pass

    def close(self):
        self.context.close()


def _visible_text(page) -> str:
    return page.evaluate("() => document.querySelector('main') ? document.querySelector('main').innerText : document.body.innerText")


def _frame_src(page, twin) -> str:
    return twin.locator("img.msslam-twin-frame").get_attribute("src")


def _exercise_twin(page, twin) -> list[str]:
    """Move every control of one twin from the keyboard or mouse; return the problems seen."""
    problems = []
    controls = twin.locator("[data-control]")
    for i in range(controls.count()):
        el = controls.nth(i)
        label = twin.locator(f"label[for='{el.get_attribute('id')}']")
        if label.count() != 1 or not label.inner_text().strip():
            problems.append(f"control {i} has no label")
        before = _frame_src(page, twin)
        kind = el.evaluate("e => e.tagName.toLowerCase() + ':' + (e.type || '')")
        if kind == "input:range":
            el.focus()
            page.keyboard.press("End" if el.input_value() != el.get_attribute("max") else "Home")
        elif kind.startswith("select"):
            el.focus()
            page.keyboard.press("ArrowDown" if el.evaluate("e => e.selectedIndex < e.options.length - 1") else "ArrowUp")
        elif kind == "input:checkbox":
            el.focus()
            page.keyboard.press("Space")
        after = _frame_src(page, twin)
        if after == before:
            problems.append(f"control {i} ({kind}, {label.inner_text() if label.count() else '?'}) did not change the figure")
    player = twin.locator("[data-action=next]")
    if player.count():
        before = _frame_src(page, twin)
        player.focus()
        page.keyboard.press("Enter")
        if _frame_src(page, twin) == before:
            problems.append("the player's step button did not change the frame")
    return problems


@pytest.fixture(scope="module")
def report(site):
    data = {}
    yield data
    out = site["root"] / "_report"
    out.mkdir(exist_ok=True)
    (out / "browser.json").write_text(json.dumps(data, indent=1, sort_keys=True))


def test_every_page_in_the_browser(site, browser, report):
    from axe_playwright_python.sync_playwright import Axe

    axe = Axe()
    shots = site["root"] / "_report" / "screenshots"
    shots.mkdir(parents=True, exist_ok=True)
    failures = []
    for name in _pages(site["root"]):
        t0 = time.perf_counter()
        visit = PageVisit(browser, site["base"] + name, site["base"])
        page = visit.page
        text = _visible_text(page)
        raw_math = [m for m in (r"\(", r"\[", "$$") if m in text]
        bad_images = page.evaluate("() => [...document.images].filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src.slice(0, 80))")
        no_alt = page.evaluate(
            "() => [...document.querySelectorAll('main img')].filter(i => !i.alt || /\\.(png|jpe?g|svg)$/i.test(i.alt.trim())).map(i => i.src.slice(-60))"
        )
        twins = page.locator("figure[data-twin]")
        twin_problems = []
        for k in range(twins.count()):
            twin = twins.nth(k)
            if twin.locator(".msslam-twin-controls").is_hidden():
                twin_problems.append(f"twin {k}: controls still hidden after the script ran")
            twin_problems += [f"twin {k}: {p}" for p in _exercise_twin(page, twin)]
        # axe-core fetches stylesheets itself (and resolves one @import against the page): judge
        # the page's own console and requests before it runs
        errors, external, failed = list(visit.errors), list(visit.external), list(visit.failed)
        result = axe.run(page)
        violations = result.response["violations"]
        by_impact = {}
        for v in violations:
            by_impact[v["impact"]] = by_impact.get(v["impact"], 0) + len(v["nodes"])
        page.screenshot(path=str(shots / (name[:-5] + ".png")), full_page=True)
        serious = [f"{v['id']} ({v['impact']}): {v['nodes'][0]['target']}" for v in violations if v["impact"] in ("serious", "critical")]
        source = site["src"] / (name[:-5] + ".md")
        live = len(re.findall(r"^\s*(?:\w+\s*=\s*)?panel\(", source.read_text(encoding="utf-8"), flags=re.M)) if source.is_file() else 0
        report[name] = {
            "requests": len(visit.requests),
            "external": len(external),
            "megabytes": round(visit.bytes / 1e6, 3),
            "html_megabytes": round((site["root"] / name).stat().st_size / 1e6, 3),
            "twins": twins.count(),
            "live_widgets": live,
            "violations": by_impact,
            "seconds": round(time.perf_counter() - t0, 1),
        }
        if twins.count() < live:
            failures.append(f"{name}: {live} live widget panels but only {twins.count()} twins")
        for what, items in (
            ("console errors", errors),
            ("external requests", external),
            ("failed requests", failed),
            ("raw maths", raw_math),
            ("undecoded images", bad_images),
            ("images without alt text", no_alt),
            ("twin problems", twin_problems),
            ("serious accessibility violations", serious),
        ):
            if items:
                failures.append(f"{name}: {what}: {items[:5]}")
        visit.close()
    assert not failures, "\n".join(failures)


def test_internal_links_and_anchors_resolve(site):
    root = site["root"]
    ids = {}
    problems = []
    for page in root.glob("*.html"):
        html = page.read_text(encoding="utf-8")
        ids[page.name] = set(re.findall(r'\bid="([^"]+)"', html))
    for page in root.glob("*.html"):
        html = page.read_text(encoding="utf-8")
        for href in re.findall(r'<a\b[^>]*\bhref="([^"]+)"', html):
            if href.startswith(("http:", "https:", "mailto:", "javascript:", "data:")):
                continue
            url = urlparse(href)
            target = page.name if not url.path else unquote(url.path)
            path = (page.parent / target).resolve()
            if not path.exists():
                problems.append(f"{page.name} -> {href}: no such file")
                continue
            if url.fragment and path.suffix == ".html" and path.parent == root.resolve():
                if url.fragment not in ids.get(path.name, set()):
                    problems.append(f"{page.name} -> {href}: no anchor #{url.fragment}")
    assert not problems, "\n".join(problems[:20])


def test_search_finds_particle(site, browser):
    visit = PageVisit(browser, site["base"] + "search.html?q=particle", site["base"])
    page = visit.page
    page.wait_for_selector("#search-results ul.search li", timeout=30_000)
    hits = page.locator("#search-results ul.search li").count()
    titles = page.locator("#search-results ul.search li a").all_inner_texts()
    visit.close()
    assert hits >= 3, titles
    assert any("particle" in t.lower() for t in titles), titles


def test_twin_screenshot_changes_when_a_control_moves(site, browser):
    """The first twin of chapter 1: the figure and its alt text follow the slider."""
    visit = PageVisit(browser, site["base"] + "01_introduction.html", site["base"])
    page = visit.page
    twin = page.locator("figure[data-twin]").first
    twin.scroll_into_view_if_needed()
    shots = site["root"] / "_report" / "screenshots"
    shots.mkdir(parents=True, exist_ok=True)
    twin.screenshot(path=str(shots / "twin-before.png"))
    alt_before = twin.locator("img").get_attribute("alt")
    gyro = twin.locator("input[type=range]").nth(1)
    gyro.focus()
    page.keyboard.press("End")
    twin.screenshot(path=str(shots / "twin-after.png"))
    alt_after = twin.locator("img").get_attribute("alt")
    readout = twin.locator("output").nth(1).inner_text()
    visit.close()
    assert alt_before != alt_after
    assert "0.05 rad" in readout and "0.05 rad" in alt_after


def test_controls_offer_only_built_values(site, browser):
    visit = PageVisit(browser, site["base"] + "01_introduction.html", site["base"])
    page = visit.page
    twin = page.locator("figure[data-twin]").first
    data = json.loads(twin.locator("script.msslam-twin-data").text_content())
    sliders = twin.locator("input[type=range]")
    for i in range(sliders.count()):
        s = sliders.nth(i)
        assert int(s.get_attribute("max")) == data["sizes"][i] - 1 and s.get_attribute("step") == "1"
        s.evaluate("e => { e.value = 999; e.dispatchEvent(new Event('input')); }")  # past the end: clamped to the last built value
        assert twin.locator("output").nth(i).inner_text() == data["texts"][i][-1]
    assert len(data["frames"]) == functools.reduce(lambda a, b: a * b, data["sizes"])
    visit.close()


def test_page_without_javascript_shows_default_figure(site, browser):
    visit = PageVisit(browser, site["base"] + "01_introduction.html", site["base"], javascript=False)
    page = visit.page
    twin = page.locator("figure[data-twin]").first
    assert twin.locator("img.msslam-twin-frame").is_visible()
    assert twin.locator(".msslam-twin-controls").is_hidden()
    assert "need JavaScript" in twin.inner_text()
    visit.close()


def test_works_from_file_url(site, browser):
    """Opened straight from disk: maths typeset and the twins switch, with no server."""
    url = (site["root"] / "03_bayes_filters.html").as_uri()
    visit = PageVisit(browser, url, "file://")
    page = visit.page
    text = _visible_text(page)
    assert r"\(" not in text and page.locator("mjx-container").count() >= 5
    twin = page.locator("figure[data-twin]").first
    assert _exercise_twin(page, twin) == []
    assert not visit.external and not visit.errors, (visit.external, visit.errors)
    visit.close()
