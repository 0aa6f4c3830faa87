"""The README's examples run as printed: its Python blocks execute, and every command line it
shows parses with the command line's own parser."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest
from excavator import cli

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks(language: str) -> list[str]:
    text = README.read_text()
    return re.findall(rf"```{language}\n(.*?)```", text, flags=re.DOTALL)


def test_the_readme_has_python_and_command_examples():
    assert len(_blocks("python")) >= 2
    assert _commands()


@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_each_python_block_of_the_readme_runs_as_printed(index):
    code = _blocks("python")[index]
    exec(compile(code, f"README.md python block {index}", "exec"), {"__name__": "__readme__"})


def _commands() -> list[list[str]]:
    commands = []
    for block in _blocks("bash") + _blocks("text"):
        for line in block.splitlines():
            line = line.split("#", 1)[0].strip()
            for part in line.split("&&"):
                words = shlex.split(part)
                if ">" in words:  # a shell redirection ends the command's own arguments
                    words = words[: words.index(">")]
                if words and words[0] == "excavator":
                    commands.append(words[1:])
    return commands


@pytest.mark.parametrize("argv", _commands(), ids=" ".join)
def test_each_command_line_of_the_readme_parses(argv):
    args = cli.build_parser().parse_args(argv)
    assert callable(args.run)
