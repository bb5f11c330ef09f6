"""curlsculpt.core.bench: the tables the bench commands write into docs/benchmarks.md."""
import pytest

from curlsculpt.core.bench import markdown_table, write_docs_table


def test_write_docs_table_replaces_only_its_block(tmp_path):
    doc = tmp_path / "b.md"
    doc.write_text("intro\n<!-- bench:a -->\nold a\n<!-- /bench:a -->\nmiddle\n<!-- bench:b -->\nold b\n<!-- /bench:b -->\n")
    table = markdown_table([{"x": 1.234567, "y": True}, {"x": 200000.4}], ["x", "y"])
    assert table == "| x | y |\n|---|---|\n| 1.235 | yes |\n| 200000 |  |\n"
    write_docs_table(doc, "a", table)
    assert doc.read_text() == ("intro\n<!-- bench:a -->\n" + table + "<!-- /bench:a -->\nmiddle\n"
                               "<!-- bench:b -->\nold b\n<!-- /bench:b -->\n")
    assert [p.name for p in tmp_path.iterdir()] == ["b.md"]          # no temporary file left


def test_write_docs_table_without_markers_says_so_and_keeps_the_file(tmp_path):
    doc = tmp_path / "b.md"
    doc.write_text("no markers here\n")
    with pytest.raises(ValueError, match="bench:drag-table"):
        write_docs_table(doc, "drag-table", "| x |\n")
    assert doc.read_text() == "no markers here\n"
