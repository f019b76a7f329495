"""BLAS keeps one thread in the programs slosh owns (the CLI, the dashboard's worker pools), and only there."""

from __future__ import annotations

import subprocess
import sys

import pytest

from slosh_core.blas import limit_blas_threads

PROBE = """
import json, sys
import numpy, scipy.linalg
from slosh_core.blas import blas_threads
before = blas_threads()
{action}
print(json.dumps([before, blas_threads()]))
"""


def probe(action: str) -> tuple[list[int], list[int]]:
    """Run ``action`` in a fresh interpreter with two BLAS threads allowed; return the counts before and after."""
    import json
    import os

    env = {**os.environ, "OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2"}
    out = subprocess.run([sys.executable, "-c", PROBE.format(action=action)], capture_output=True, text=True,
                         env=env, check=True, timeout=120)
    return tuple(json.loads(out.stdout.strip().splitlines()[-1]))


def test_importing_slosh_core_leaves_blas_alone():
    before, after = probe("import slosh_core")
    assert before and after == before and max(before) == 2


def test_the_cli_limits_blas_to_one_thread():
    before, after = probe("from slosh_core.cli import main; main(['linear', '--preset', 'A', '--json'])")
    assert max(before) == 2 and set(after) == {1}


def test_the_dashboard_pools_limit_blas_to_one_thread():
    pytest.importorskip("panel")
    before, after = probe("from app.runner import named_pool; named_pool('probe', 1)")
    assert max(before) == 2 and set(after) == {1}


@pytest.mark.parametrize("bad", [0, -1, 1.5, "2"])
def test_bad_thread_counts_are_refused(bad):
    with pytest.raises(ValueError, match="threads"):
        limit_blas_threads(bad)
