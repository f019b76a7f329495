"""Real-browser fixtures: the dashboard served on loopback, Debian's chromium driven by playwright.

    def test_something(app_page, console_errors, screenshot):
        app_page.get_by_text("slosh").wait_for()
        screenshot("something")
        assert console_errors == []

`app_page` is a fresh browser context (no shared cookies or storage) on the served app, once it is
connected and rendered. The browser reaches loopback only: a request to any other host is aborted and
listed in `offhost_requests` (so runs behave the same with and without internet, and a page that would
need the internet in a classroom shows up). Every UI test skips, with the reason, when chromium or
playwright is missing.
"""

from __future__ import annotations

import os
import re
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.servers import serve

CHROMIUM = os.environ.get("SLOSH_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
TIMEOUT_MS = 20_000
OFFHOST = re.compile(r"^(https?|wss?)://(?!(127\.0\.0\.1|localhost)(:\d+)?/)")
DOCUMENT_IDLE = "document idle"
"""BokehJS logs "document idle at N ms" once the page is connected and every root is rendered."""


def pytest_collection_modifyitems(items):
    here = Path(__file__).parent
    for item in items:
        if here in Path(item.path).parents:
            item.add_marker(pytest.mark.ui)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    report = yield
    server = item.funcargs.get("panel_server") if hasattr(item, "funcargs") else None
    if report.failed and server is not None:
        report.sections.append(("panel server log (tail)", server.log(tail=80)))
    return report


@pytest.fixture(scope="session")
def sync_api():
    """Return playwright's sync API module, or skip the UI tests."""
    try:
        from playwright import sync_api
    except ImportError as error:
        pytest.skip(f"UI tests need the playwright package: {error}")
    if not os.access(CHROMIUM, os.X_OK):
        pytest.skip(f"UI tests need chromium at {CHROMIUM} (apt-get install chromium, or set SLOSH_CHROMIUM)")
    return sync_api


@pytest.fixture(scope="session")
def browser(sync_api):
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield browser
        browser.close()


@pytest.fixture(scope="session")
def panel_server(sync_api, tmp_path_factory):
    """The dashboard served by `panel serve app` on 127.0.0.1 for the whole UI session."""
    server = serve("app", log_path=tmp_path_factory.mktemp("ui-server") / "server.log")
    yield server
    server.stop()


@pytest.fixture
def offhost_requests(browser) -> list[str]:
    """The URLs the page tried to load from hosts other than loopback (each was aborted)."""
    return []


@pytest.fixture
def page(browser, offhost_requests):
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    context.set_default_timeout(TIMEOUT_MS)

    def abort(route):
        offhost_requests.append(route.request.url)
        route.abort()

    context.route(OFFHOST, abort)
    page = context.new_page()
    yield page
    context.close()


@pytest.fixture
def console_errors(page) -> list[str]:
    """Collect the page's console errors and uncaught exceptions, from before the page loads.

    A failed load of an off-host resource is left out: `offhost_requests` holds it.
    """
    errors: list[str] = []

    def on_console(message):
        offhost_failure = message.text.startswith("Failed to load resource") and \
            OFFHOST.match(message.location.get("url", ""))
        if message.type == "error" and not offhost_failure:
            errors.append(f"console: {message.text} ({message.location.get('url', '')})")

    page.on("console", on_console)
    page.on("pageerror", lambda error: errors.append(f"pageerror: {error}"))
    return errors


@pytest.fixture
def bokeh_warnings(page) -> list[str]:
    """Collect the warnings BokehJS logs (``[bokeh 3.x] …``), from before the page loads."""
    warnings: list[str] = []
    page.on("console", lambda message: warnings.append(message.text)
            if message.type == "warning" and message.text.startswith("[bokeh") else None)
    return warnings


@pytest.fixture
def open_app(page, panel_server, console_errors):
    """Return a function that loads `path` (default the app) and returns once it is connected and rendered."""

    def open_app(path: str = "/app"):
        with page.expect_console_message(lambda message: DOCUMENT_IDLE in message.text):
            response = page.goto(panel_server.url(path))
        assert response is not None and response.ok, f"GET {path}: {response and response.status}"
        return page

    return open_app


@pytest.fixture
def app_page(open_app):
    """The served app in a fresh browser context, connected and rendered."""
    return open_app()


@pytest.fixture
def screenshot(page, tmp_path) -> Callable[[str], Path]:
    """Return a function that saves a full-page PNG as tmp_path/<name>.png and returns its path."""

    def screenshot(name: str) -> Path:
        path = tmp_path / f"{name}.png"
        page.screenshot(path=str(path), full_page=True)
        return path

    return screenshot


def wait_until(condition: Callable[[], object], timeout: float = 10.0, interval: float = 0.1, message: str = ""):
    """Return once `condition()` is truthy (or returns without an AssertionError); fail after `timeout` s."""
    deadline = time.perf_counter() + timeout
    while True:
        try:
            result = condition()
            if result or result is None:
                return result
            error = None
        except AssertionError as failure:
            error = failure
        if time.perf_counter() > deadline:
            raise AssertionError(message or f"condition not met within {timeout} s") from error
        time.sleep(interval)
