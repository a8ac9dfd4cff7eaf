"""The documentation describes the software as it is: a README that fits a product page, cards in
one layout, help that fits a screen, links that resolve."""

from __future__ import annotations

import glob
import os
import re
import subprocess

import pytest
from click.testing import CliRunner

from ronin_cli.cli import cli

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CARD_SECTIONS = ("Model details", "Intended use", "Out-of-scope use", "Training data", "Evaluation",
                 "Limitations and known failure cases", "Reproduce", "Citation")


def _read(path: str) -> str:
    with open(os.path.join(ROOT, path), encoding="utf-8") as handle:
        return handle.read()


def test_readme_is_a_product_page_and_links_resolve():
    text = _read("README.md")
    assert len(text.splitlines()) <= 300
    for target in re.findall(r"\]\(([^)#]+)\)", text):
        assert os.path.exists(os.path.join(ROOT, target)), target
    assert os.path.exists(os.path.join(ROOT, "LICENSE")) and "MIT" in _read("LICENSE")
    from ronin_cli import __version__

    assert f'version = "{__version__}"' in _read("pyproject.toml")
    assert f"## {__version__} (" in _read("CHANGELOG.md")   # every version says what changed


@pytest.mark.parametrize("card", sorted(glob.glob(os.path.join(ROOT, "models", "*.md"))), ids=os.path.basename)
def test_every_card_has_the_hub_layout(card):
    text = open(card, encoding="utf-8").read()
    assert len(text.splitlines()) <= 150
    headings = [ln[3:].strip() for ln in text.splitlines() if ln.startswith("## ")]
    assert headings == list(CARD_SECTIONS)
    assert "licen" in text.lower()


def test_every_shipped_model_has_a_card():
    from ronin_cli.model_card import card_path

    for model in glob.glob(os.path.join(ROOT, "models", "*.onnx")):
        assert card_path(model) == os.path.splitext(model)[0] + ".md", model


@pytest.mark.parametrize("command", ["", "predict", "evaluate", "info", "simulate", "train", "benchmark",
                                     "stream", "verify", "export"])
def test_help_fits_a_screen(command):
    result = CliRunner().invoke(cli, [*command.split(), "--help"], terminal_width=80)
    assert result.exit_code == 0
    assert len(result.output.splitlines()) <= 60, command


def test_info_shows_the_cards_key_facts():
    result = CliRunner().invoke(cli, ["info", "resnet_light_int8"])
    assert result.exit_code == 0, result.output
    assert "ronin_resnet_light_int8.md" in result.output
    assert "OxIOD validation (mean of 8 walks): ATE 1.30 / RTE 1.52 m" in result.output
    assert "intended use:" in result.output and "ronin.quantization" in result.output


def test_no_numbered_work_periods_in_tracked_text():
    try:
        done = subprocess.run(["git", "grep", "-Iil", "-E", "sessions? [0-9]"], cwd=ROOT, capture_output=True,
                              text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        pytest.skip("git is not available")
    if done.returncode not in (0, 1):
        pytest.skip("not a git checkout")
    assert done.stdout.split() == []
