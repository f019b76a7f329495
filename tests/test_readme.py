"""The README's promises: two set-up commands that do not share an environment, CLI examples that parse as
they stand, and a true sentence about where `slosh reproduce` writes."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from slosh_core.cli import build_parser

README = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")


def code_blocks(text: str) -> list[str]:
    return re.findall(r"^```[a-z]*\n(.*?)^```", text, flags=re.S | re.M)


def section(title: str) -> str:
    match = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", README, flags=re.S | re.M)
    assert match, f"README has no section {title!r}"
    return match.group(1)


def cli_examples() -> list[str]:
    lines = [line.split("  #")[0].strip() for block in code_blocks(section("Command line")) for line in block.splitlines()]
    return [line for line in lines if line.startswith("slosh ")]


def test_two_setup_commands_with_their_own_environments():
    commands = [block.strip() for block in code_blocks(section("Set up"))]
    assert len(commands) == 2, commands
    serve, tests = commands
    venv = [re.search(r"python3 -m venv (\S+)", c).group(1) for c in commands]
    assert venv[0] != venv[1], "the test command must not reuse the dashboard's environment"
    assert "panel serve app" in serve and "pytest" in tests
    assert "second terminal" in section("Set up"), "say where to run the tests while the server blocks"


def test_cli_examples_are_many():
    assert len(cli_examples()) >= 8


@pytest.mark.parametrize("line", cli_examples())
def test_cli_example_parses_as_it_stands(line):
    assert "[" not in line and "…" not in line, f"not pasteable: {line}"
    argv = shlex.split(line)[1:]
    build_parser().parse_args(argv)  # argparse exits (status 2) on an unknown flag or a missing value


def test_reproduce_sentence_matches_the_default_output_folder():
    default = build_parser().parse_args(["reproduce"]).out
    assert f"`./{default}/`" in README
    assert f"writes into `./{default}/`" in README or f"written to ./{default}/" in README
