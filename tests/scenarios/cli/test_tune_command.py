"""The tune command (scenarios/cli/tune_command.py): a missing tune file is refused."""

import pytest

from scenarios.cli import main


def test_the_cli_refuses_a_missing_tune_file(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["tune", "no-such-tune"])
    assert stop.value.code == 2
    assert "no-such-tune" in capsys.readouterr().err
