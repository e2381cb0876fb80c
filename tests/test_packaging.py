"""What the installed toolkit says of itself: its version, its licence, its type hints."""

from importlib.metadata import metadata, version
from pathlib import Path

import pytest

import controllers
import scenarios
import suspension
from scenarios.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_the_version_is_the_installed_packages(capsys):
    assert suspension.__version__ == version("truck-suspension")
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"truck-suspension {version('truck-suspension')}"


def test_the_licence_file_is_the_one_the_metadata_names():
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("MIT License") and "MIT" in str(metadata("truck-suspension"))


@pytest.mark.parametrize("package", [suspension, controllers, scenarios])
def test_every_package_ships_its_type_hints(package):
    assert (Path(package.__file__).parent / "py.typed").exists()
