"""The dashboard in a real browser: it loads, shows its title, logs no error, needs no other host."""

import pytest

pytestmark = pytest.mark.ui


def test_page_loads_with_title_and_no_console_errors(app_page, console_errors, screenshot):
    title = app_page.title()
    assert "slosh" in title.lower()
    app_page.get_by_text(title, exact=True).first.wait_for(state="visible")
    app_page.wait_for_load_state("networkidle")
    path = screenshot("smoke")
    assert path.stat().st_size > 10_000, "the screenshot is blank"
    assert console_errors == []


def test_page_needs_no_other_host(app_page, offhost_requests):
    """An offline classroom must get the whole page, and students' browsers must contact nobody else."""
    app_page.wait_for_load_state("networkidle")
    assert offhost_requests == []
