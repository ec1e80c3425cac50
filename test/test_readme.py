"""The README's parameter table is the one generated from the schema (they cannot drift)."""
from pathlib import Path

from rotor_dynamics.core.schema import SCHEMA, markdown_table

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_parameter_table_is_generated_from_the_schema():
    text = README.read_text()
    begin, end = "<!-- parameters:begin -->\n", "\n<!-- parameters:end -->"
    assert begin in text and end in text
    table = text[text.index(begin) + len(begin):text.index(end)]
    assert table == markdown_table()
    assert all(f"`{p.name}`" in table for p in SCHEMA)


def test_readme_names_the_ci_test_command():
    ci = (Path(__file__).resolve().parent.parent / ".ci" / "run").read_text()
    assert "make test" in ci and "make test" in README.read_text()
