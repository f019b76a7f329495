"""Hand-made links: an overlong, list-valued or malformed query value is dropped before Panel parses it, the page
builds and says what it ignored, and the rest of the link still applies."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from panel.io.location import Location

from app.links import MAX_PARAMETERS, MAX_QUERY_CHARS, MAX_VALUE_CHARS, clean_query
from app.main import build_page
from app.runner import run_inline
from app.session import AppSession
from app.testing import ManualClock, ManualExecutor

pytestmark = pytest.mark.usefixtures("isolated_app")

HUGE = "9" * 5000


def linked_session(search: str) -> tuple[AppSession, Location]:
    s = AppSession(executor=ManualExecutor(), dispatch=run_inline, clock=ManualClock())
    location = Location(search=search)
    s.connect(location=location)
    build_page(s, location=location)
    s.start()
    return s, location


def test_panel_itself_cannot_read_the_raw_query():
    """The reason for app.links: without it, Panel's own parsing raises on a long run of digits."""
    with pytest.raises(ValueError, match="digits"):
        Location(search=f"?nu_x={HUGE}").query_params  # noqa: B018


def test_a_5000_digit_value_is_ignored_with_a_message_and_the_rest_applies():
    s, location = linked_session(f"?nu_x={HUGE}&E_ex=0.005&tab=1")
    try:
        assert s.state.nu_x == 0.9 and s.state.E_ex == 0.005
        assert "nu_x (5000 characters) was ignored" in s.message and str(MAX_VALUE_CHARS) in s.message
        assert HUGE not in location.search and "E_ex=0.005" in location.search
    finally:
        s.close()


@pytest.mark.parametrize("search, fragment", [
    ("?nu_x=[0.8, 0.9]", "nu_x was ignored: it must be a single value"),
    ("?E_ex={\"a\": 1}", "E_ex was ignored"),
    ("?nu_x=" + "[" * 500, "was ignored"),
    ("?" + "&".join(f"k{i}=1" for i in range(MAX_PARAMETERS + 5)), f"more than {MAX_PARAMETERS} parameters"),
    ("?x=" + "1" * (MAX_QUERY_CHARS + 1), "was ignored: at most"),
])
def test_malformed_links_are_named_in_the_message(search, fragment):
    s, _ = linked_session(search)
    try:
        assert fragment in s.message and s.state.nu_x == 0.9
    finally:
        s.close()


def test_a_clean_link_is_left_as_it_is():
    assert clean_query("?nu_x=0.85&preset=B&tank=true") == ("?nu_x=0.85&preset=B&tank=true", [])
    assert clean_query("") == ("", []) and clean_query("?") == ("", [])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(["nu_x", "E_ex", "preset", "tab", "dt", "mode", "zzz", "E_count"]),
                          st.one_of(st.text(max_size=300), st.from_regex(r"[0-9eE.+\-\[\]{}]{0,6000}", fullmatch=True))),
                max_size=6))
def test_any_query_cleans_to_one_panel_can_parse(pairs):
    from urllib.parse import urlencode

    search, _ = clean_query("?" + urlencode(pairs))
    Location(search=search).query_params  # noqa: B018 - must not raise


def test_a_link_to_a_wider_custom_tank_carries_its_wider_ring():
    s, _ = linked_session("?preset=custom&d=10&h=8&baffle=true&baffle_w=3&baffle_D=2")
    try:
        assert (s.state.d, s.state.baffle_w, s.state.baffle_D) == (10.0, 3.0, 2.0) and s.message == ""
    finally:
        s.close()
