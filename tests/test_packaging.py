"""Packaging says what the code uses: the core runs without the dashboard's packages, and every imported
third-party package is declared in pyproject.toml (core dependencies or the extra that needs it)."""

import ast
import subprocess
import sys
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

REPO = Path(__file__).resolve().parents[1]
DASHBOARD_AND_EXTRAS = ("panel", "holoviews", "bokeh", "param", "pandas", "plotly", "dask", "distributed",
                        "matplotlib")
IMPORT_NAME = {"yaml": "pyyaml", "distributed": "dask"}
"""Import names whose distribution is named otherwise."""

BLOCKER = f"""
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in {DASHBOARD_AND_EXTRAS!r}:
            raise ImportError('blocked for the test: ' + name)
sys.meta_path.insert(0, Block())
"""


def test_the_core_runs_without_the_dashboard_dask_or_matplotlib():
    script = BLOCKER + """
import pkgutil, importlib, slosh_core
for m in pkgutil.walk_packages(slosh_core.__path__, 'slosh_core.'):
    if m.name != 'slosh_core.cli.__main__':
        importlib.import_module(m.name)
from slosh_core import preset, simulate, sweep, SweepSettings, linear_frequencies
r = simulate(preset('A'), t_end=10, dt=0.1)
s = sweep(preset('A'), [0.8, 0.9], SweepSettings(t_per=20, dt=0.1), cache=False)
from slosh_core.cli import main
assert main(['linear', '--preset', 'B']) == 0
print('core ok', len(r.t), sorted(s))
"""
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=REPO, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "core ok 101 ['down', 'up']" in out.stdout


def _third_party_imports(folder: Path) -> set[str]:
    names = set()
    for path in folder.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n not in ("slosh_core", "app", "tests")}


def _declared(*groups: str) -> set[str]:
    with open(REPO / "pyproject.toml", "rb") as f:
        project = tomllib.load(f)["project"]
    reqs = list(project["dependencies"])
    for group in groups:
        reqs += project["optional-dependencies"][group]
    return {canonicalize_name(Requirement(r).name) for r in reqs}


def test_every_imported_package_is_declared():
    for folder, groups in (("slosh_core", ("dask", "figures")), ("app", ("app", "dask"))):
        used = {canonicalize_name(IMPORT_NAME.get(n, n)) for n in _third_party_imports(REPO / folder)}
        assert used <= _declared(*groups), f"{folder} imports undeclared packages: {used - _declared(*groups)}"
    core = {canonicalize_name(IMPORT_NAME.get(n, n)) for n in _third_party_imports(REPO / "slosh_core")}
    assert not core & {"panel", "holoviews", "bokeh", "param", "pandas", "plotly"}, "the core imports the dashboard"
