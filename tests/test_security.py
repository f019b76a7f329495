"""Security of the served dashboard: basic auth keeps out who has no password, static routes serve no other
file, and crafted websocket messages cannot put an out-of-range or non-numeric value into the state.

The crafted messages are sent the way a hostile page would: a Bokeh client with its own property
validation switched off sets the slider model's `value` and `value_throttled` to values the page's
slider could never produce. What the
server holds is then read back through a second connection to the same session.
"""

import http.client
import http.cookiejar
import importlib
import math
import pkgutil
import time
import urllib.error
import urllib.parse
import urllib.request
from contextlib import closing
from dataclasses import dataclass

import panel.models
import pytest
from bokeh.client import pull_session
from bokeh.core.property.validation import validate
from bokeh.models import Slider

from tests.servers import serve

# The client must know every model class a served document may hold; Panel imports some lazily (MathJax, …).
for _module in pkgutil.iter_modules(panel.models.__path__):
    importlib.import_module(f"panel.models.{_module.name}")


@dataclass(frozen=True)
class CraftedTarget:
    """A served app, the title of a slider linked to a bounded state parameter, and (optionally) the prefix
    of a text pane that shows the state's value, for a second look at the state itself."""

    app: str
    slider: str
    echo_prefix: str | None = None

    @property
    def endpoint(self):
        return f"/{self.app.removesuffix('.py').rsplit('/', 1)[-1]}"


FIXTURE = CraftedTarget("tests/fixtures/bounded_slider_app.py", slider="ν_x", echo_prefix="nu_x=")
TARGETS = (FIXTURE, CraftedTarget("app", slider="ν_x"), CraftedTarget("app", slider="E_ex"),
           CraftedTarget("app", slider="ζ_x"), CraftedTarget("app", slider="Baffle width w (cm)"))
"""The fixture (whose text pane shows the state itself) and the dashboard's own sliders."""

PASSWORD = "Correct-Horse-7"
COOKIE_SECRET = "test-cookie-secret-" + "0" * 24


class NoRedirect(urllib.request.HTTPRedirectHandler):
    """Let a redirect surface as an HTTPError, so a test can see where it points."""

    def redirect_request(self, *args, **kwargs):
        return None


@pytest.fixture(scope="module")
def auth_server(tmp_path_factory):
    server = serve("app", log_path=tmp_path_factory.mktemp("auth") / "server.log",
                   extra=("--basic-auth", PASSWORD, "--cookie-secret", COOKIE_SECRET))
    yield server
    server.stop()


@pytest.fixture(scope="module")
def crafted_server(tmp_path_factory):
    targets = dict.fromkeys([FIXTURE.app, "app"])
    server = serve(*targets, endpoint=FIXTURE.endpoint, log_path=tmp_path_factory.mktemp("crafted") / "server.log")
    yield server
    server.stop()


def get(url, opener=None):
    """Return (status, Location header, body) of a GET that does not follow redirects."""
    opener = opener or urllib.request.build_opener(NoRedirect)
    try:
        with opener.open(url, timeout=10) as response:
            return response.status, response.headers.get("Location"), response.read().decode()
    except urllib.error.HTTPError as error:
        return error.code, error.headers.get("Location"), error.read().decode(errors="replace")


def logged_in_opener(server, password):
    """Return a cookie-keeping opener after posting `password` to the login form, and the redirect it got."""
    jar = http.cookiejar.CookieJar()
    opener = urllib.request.build_opener(urllib.request.HTTPCookieProcessor(jar), NoRedirect)
    get(server.url("/login"), opener)
    form = urllib.parse.urlencode({"username": "student", "password": password}).encode()
    try:
        opener.open(server.url("/login"), data=form, timeout=10)
        location = None
    except urllib.error.HTTPError as error:
        location = error.headers.get("Location")
    return opener, location


def test_unauthenticated_request_is_sent_to_the_login_page(auth_server):
    status, location, _ = get(auth_server.url("/app"))
    assert status == 302 and urllib.parse.urlparse(urllib.parse.urljoin(auth_server.url("/app"), location)).path == "/login"
    status, _, page = get(auth_server.url("/login"))
    assert status == 200 and 'type="password"' in page


def test_unauthenticated_websocket_is_refused(auth_server):
    with pytest.raises(OSError, match="403"):
        pull_session(url=auth_server.url("/app"))


def test_wrong_password_is_refused_and_right_one_admitted(auth_server):
    opener, location = logged_in_opener(auth_server, "correct-horse-7")
    assert "error=" in location
    assert get(auth_server.url("/app"), opener)[0] == 302
    opener, _ = logged_in_opener(auth_server, PASSWORD)
    status, _, page = get(auth_server.url("/app"), opener)
    assert status == 200 and "<title>" in page


def test_liveness_answers_without_login_and_says_nothing_else(auth_server):
    """The container's HEALTHCHECK has no password; the endpoint must not need one, nor reveal anything."""
    status, _, body = get(auth_server.url("/liveness"))
    assert status == 200 and body == '{"/liveness": true}'


@pytest.mark.parametrize("path", [
    "/static/../../../../etc/passwd",
    "/static/..%2f..%2f..%2f..%2fetc%2fpasswd",
    "/static/extensions/panel/%2e%2e/%2e%2e/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
    "/app/static/..%2f..%2f..%2fpyproject.toml",
    "/components/..%2f..%2f..%2f..%2fetc%2fpasswd",
])
def test_static_routes_serve_no_other_file(auth_server, path):
    connection = http.client.HTTPConnection("127.0.0.1", auth_server.port, timeout=10)
    connection.request("GET", path)  # sent as written: urllib would normalise the dots away
    response = connection.getresponse()
    body = response.read()
    assert response.status >= 400 and b"root:" not in body and b"[build-system]" not in body


def find_slider(document, title):
    sliders = [m for m in document.models if isinstance(m, Slider) and m.title == title]
    assert len(sliders) == 1, f"expected one slider titled {title!r}, found {[m.title for m in sliders]}"
    return sliders[0]


def echo_text(document, prefix):
    texts = [m.text for m in document.models if isinstance(getattr(m, "text", None), str) and prefix in m.text]
    assert len(texts) == 1, f"expected one text showing {prefix!r}, found {len(texts)}"
    return texts[0]


def server_holds(server, target, session_id, expected, timeout=5.0):
    """Return what the server's copy of the session shows once its slider holds `expected` (or at timeout)."""
    deadline = time.perf_counter() + timeout
    while True:
        with closing(pull_session(session_id=session_id, url=server.url(target.endpoint))) as view:
            value = find_slider(view.document, target.slider).value
            echo = echo_text(view.document, target.echo_prefix) if target.echo_prefix else None
        if value == expected or time.perf_counter() > deadline:
            return value, echo
        time.sleep(0.1)


def push(session, slider, **changes):
    """Send `changes` to the server as the page would, minus the page's own checks; wait for the server's reply.

    A `value` goes out twice, as `value` and `value_throttled` (what the page sends when a slider is
    released), so the crafted value reaches a state linked either way.
    """
    if "value" in changes:
        changes["value_throttled"] = changes["value"]
    with validate(False):
        for attr, value in changes.items():
            slider.set_from_json(attr, value)  # as a change from BokehJS arrives; also sets read-only properties
    session.force_roundtrip()


@pytest.mark.parametrize("target", TARGETS, ids=lambda t: f"{t.endpoint}:{t.slider}")
def test_crafted_values_are_refused_and_the_state_keeps_its_value(crafted_server, target):
    with closing(pull_session(url=crafted_server.url(target.endpoint))) as session:
        slider = find_slider(session.document, target.slider)
        low, high = slider.start, slider.end
        valid = round(round((low + 0.37 * (high - low)) / slider.step) * slider.step, 6)  # a value the slider offers
        push(session, slider, value=valid)
        value, echo = server_holds(crafted_server, target, session.id, valid)
        assert value == valid, "the valid control value never reached the server: the test would prove nothing"
        if target.echo_prefix:
            assert repr(valid) in echo

        crafted = [high + 10 * (high - low), low - (high - low), "0.9; import os", [1.0], None, math.nan, math.inf]
        for bad in crafted:
            push(session, slider, value=bad)
            value, echo = server_holds(crafted_server, target, session.id, valid)
            assert value == valid, f"after pushing {bad!r} the server's slider holds {value!r}, not {valid!r}"
            if target.echo_prefix:
                assert repr(valid) in echo, f"after pushing {bad!r} the state shows {echo!r}"

        # A page that first widens its slider still cannot move the state past the declared bounds.
        push(session, slider, end=high * 100, value=high * 50)
        value, echo = server_holds(crafted_server, target, session.id, valid)
        assert value == valid and (not target.echo_prefix or repr(valid) in echo)

    log = crafted_server.log(tail=10_000)
    assert "failed to validate" in log and "must be at most" in log and "must be at least" in log


def test_dashboard_offers_no_file_or_path_input(crafted_server):
    """Nothing the page sends is used as a file path: the served dashboard has no widget that takes one."""
    with closing(pull_session(url=crafted_server.url("/app"))) as session:
        models = list(session.document.models)
    uploads = {type(m).__name__ for m in models} & {"FileInput", "FileDropper", "FileSelector"}
    assert not uploads, f"the dashboard takes files from the page: {uploads}"
    text_inputs = [m.title for m in models if type(m).__name__ in ("TextInput", "TextAreaInput", "AutocompleteInput")]
    assert not [t for t in text_inputs if any(w in (t or "").lower() for w in ("path", "file", "dir"))], text_inputs
