"""The README's result tables are what `python docs/readme_tables.py` generates."""

from __future__ import annotations

import importlib.util

import pytest

from solver.paths import REPO_ROOT

_spec = importlib.util.spec_from_file_location(
    "readme_tables", REPO_ROOT / "docs" / "readme_tables.py"
)
readme_tables = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(readme_tables)
README = (REPO_ROOT / "README.md").read_text()


def test_every_marked_table_has_a_generator_and_back():
    names = readme_tables.marker_names(README)
    assert sorted(names) == sorted(readme_tables.TABLES)
    assert len(names) == len(set(names))


def test_replace_block_keeps_the_rest_and_refuses_broken_markers():
    text = "head\n<!-- table:t -->\nold\n| 1 |\n<!-- /table:t -->\ntail\n"
    new = readme_tables.replace_block(text, "t", "| 2 |")
    assert new == "head\n<!-- table:t -->\n\n| 2 |\n\n<!-- /table:t -->\ntail\n"
    assert readme_tables.replace_block(new, "t", "| 2 |") == new  # a fixed point
    for broken in (
        "<!-- table:t -->\n",  # no closing marker
        "<!-- /table:t -->\n<!-- table:t -->\n",  # closing first
        "<!-- table:t -->\n<!-- /table:t -->\n<!-- table:t -->\n<!-- /table:t -->\n",
    ):
        with pytest.raises(ValueError, match="table:t"):
            readme_tables.replace_block(broken, "t", "x")


def test_check_reports_a_stale_table(tmp_path, monkeypatch):
    doc = tmp_path / "README.md"
    doc.write_text("<!-- table:t -->\n\n| typed by hand |\n\n<!-- /table:t -->\n")
    monkeypatch.setitem(readme_tables.TABLES, "t", lambda: "| generated |")
    diff = readme_tables.check(["t"], doc)
    assert "-| typed by hand |" in diff and "+| generated |" in diff
    monkeypatch.setattr(readme_tables, "README", doc)
    assert readme_tables.main(["--check", "t"]) == 1  # and changes nothing
    assert "typed by hand" in doc.read_text()
    assert readme_tables.main(["t"]) == 0  # rewrites
    assert readme_tables.check(["t"], doc) == "" and "generated" in doc.read_text()
    assert readme_tables.main(["--check", "t"]) == 0


def test_readme_calibration_table_is_generated():
    """About a second: one modal analysis and one static solution of the shipped rotor."""
    diff = readme_tables.check(["calibration"])
    assert diff == "", "run `python docs/readme_tables.py calibration`\n" + diff


@pytest.mark.slow  # a coupled load sweep over 8 loads
def test_readme_load_sweep_table_is_generated():
    diff = readme_tables.check(["load-sweep"])
    assert diff == "", "run `python docs/readme_tables.py load-sweep`\n" + diff


def test_unknown_table_is_an_error(capsys):
    with pytest.raises(SystemExit):
        readme_tables.main(["no-such-table"])
    assert "unknown table(s) no-such-table" in capsys.readouterr().err
