"""The debugging tools are on the ``effinav`` command, each with a runnable example."""

from __future__ import annotations

import pytest

from app.cli import build_parser


@pytest.mark.parametrize("command", ["inspect", "compare", "replay"])
def test_debug_commands_have_help_with_an_example(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        build_parser().parse_args([command, "--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert "example:" in text and f"effinav {command}" in text
