"""What a link's query string may hold before Panel reads it.

Panel parses the page's query string itself (``Location.query_params``), before the app can look at a value:
a run of digits becomes ``int(value)``, which Python refuses beyond 4300 digits, and a value that starts with
``[`` or ``{`` goes to ``json.loads`` / ``ast.literal_eval``. A hand-made link with ``?nu_x=`` and 5000 digits
then raised in every sync and left a blank page. Two defences:

- :func:`allow_link_digits` lets Python read integers as long as any URL the server accepts (Tornado refuses
  request headers beyond 64 KiB; reading 65 536 digits takes about 20 ms), so Panel's parsing of the raw link,
  which happens before the app runs, cannot raise;
- :func:`clean_query` then drops such values from the page's ``search``, so the page, the URL and the state
  only ever hold a short, well-formed query, and the page says what was left out.

Every value slosh writes into its links is a number, a name or a flag, far below :data:`MAX_VALUE_CHARS`.
"""

from __future__ import annotations

import sys
from urllib.parse import parse_qsl, urlencode

MAX_VALUE_CHARS = 100
"""Longest value a link may give one parameter (slosh's own are at most about 20 characters)."""

MAX_PARAMETERS = 200
"""Most parameters a link may carry (slosh's own are about 50 with 12 modes)."""

MAX_QUERY_CHARS = 8192
"""Longest query string read at all (beyond it, the link's parameters are ignored)."""


LINK_DIGITS = 70_000
"""Longest integer Python may read in the server process: above the 64 KiB a request's headers may hold."""


def allow_link_digits() -> None:
    """Let this process read integers of up to :data:`LINK_DIGITS` digits (Python's default stops at 4300)."""
    if sys.get_int_max_str_digits() and sys.get_int_max_str_digits() < LINK_DIGITS:
        sys.set_int_max_str_digits(LINK_DIGITS)


def clean_query(search: str) -> tuple[str, list[str]]:
    """Return ``search`` (``'?a=1&b=2'`` or ``''``) without the values a link may not hold, and why each was
    dropped (one sentence each, for the page's message).

    Dropped: values longer than :data:`MAX_VALUE_CHARS`, lists and dicts (``[``, ``{``: slosh's links hold none),
    parameters beyond the first :data:`MAX_PARAMETERS`, and the whole query if it is longer than
    :data:`MAX_QUERY_CHARS`.
    """
    query = (search or "").removeprefix("?")
    if not query:
        return "", []
    if len(query) > MAX_QUERY_CHARS:
        return "", [f"The link's query ({len(query)} characters) was ignored: at most {MAX_QUERY_CHARS} are read."]
    kept, problems = [], []
    for i, (key, value) in enumerate(parse_qsl(query, keep_blank_values=True)):
        name = key[:40] + ("…" if len(key) > 40 else "")
        if i >= MAX_PARAMETERS:
            problems.append(f"The link carries more than {MAX_PARAMETERS} parameters: the rest were ignored.")
            break
        if len(value) > MAX_VALUE_CHARS or len(key) > MAX_VALUE_CHARS:
            problems.append(f"The link's {name} ({len(value)} characters) was ignored: values are at most "
                            f"{MAX_VALUE_CHARS} characters.")
        elif value.lstrip().startswith(("[", "{")):
            problems.append(f"The link's {name} was ignored: it must be a single value, not a list.")
        else:
            kept.append((key, value))
    if not problems:
        return "?" + query, []
    return ("?" + urlencode(kept)) if kept else "", problems
