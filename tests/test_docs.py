"""The documentation follows the code: the config reference is the schema, the CLI page
names every command and figure, pages cite the paper, not a path outside the repository."""

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = ["README.md", "docs/user-guide.md", "docs/cli.md", "docs/file-formats.md",
         "docs/config-reference.md", "docs/theory.md", "docs/development.md"]


def _make_docs():
    spec = importlib.util.spec_from_file_location("make_docs", ROOT / "tools" / "make_docs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_config_reference_is_generated_from_the_schema():
    """Fails when a key, unit, default or range changes without `python tools/make_docs.py`."""
    text = (ROOT / "docs" / "config-reference.md").read_text()
    assert text == _make_docs().config_reference(), "run: python tools/make_docs.py"


def test_config_reference_lists_every_key_with_its_unit_and_default():
    from gyrowave.config import all_keys, key_info

    text = (ROOT / "docs" / "config-reference.md").read_text()
    for key in all_keys():
        info = key_info(key)
        row = next((ln for ln in text.splitlines() if ln.startswith(f"| `{key}` |")), None)
        assert row is not None, key
        cells = [c.strip() for c in row.split(" | ")]
        assert cells[2] == (info["unit"] or ""), (key, cells)
        default = info["default"]
        shown = f'`"{default}"`' if isinstance(default, str) else (
            f"`{default:g}`" if isinstance(default, float) else f"`{default}`")
        if default is None:  # a stated key (wave.height, wave.period)
            shown = "(not given)"
        assert cells[3] == shown, (key, cells)


def test_cli_page_documents_every_command_and_figure():
    from gyrowave.cli import build_parser
    from gyrowave.plots import FIGURES

    text = (ROOT / "docs" / "cli.md").read_text()
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name in sub.choices:
        assert f"## gyrowave {name}" in text, name
    for name in FIGURES:
        assert f"| `{name}` |" in text, name


@pytest.mark.parametrize("page", PAGES)
def test_pages_cite_the_paper_not_a_path_outside_the_repository(page):
    text = (ROOT / page).read_text()
    assert "shared/paper" not in text and "/work/" not in text
    if page in ("README.md", "docs/user-guide.md"):
        assert "Recharging autonomous underwater vehicles from ambient" in text
        assert "Townsend" in text and "Shenoi" in text


def test_relative_links_resolve():
    for page in PAGES:
        path = ROOT / page
        for target in re.findall(r"\]\(([^)#:]+)(?:#[^)]*)?\)", path.read_text()):
            assert (path.parent / target).exists(), (page, target)


def test_license_matches_pyproject():
    import tomllib

    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert meta["license"]["text"] == "MIT"
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
