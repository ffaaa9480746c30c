"""Generated blocks are replaced between their markers only, and a page without them is refused."""

import pytest

from studies.tools import generated

MARKS = generated.markers("table", "python -m some.report DIR")


def test_a_block_is_replaced_between_its_markers_and_nothing_else(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(f"# title\n\n{MARKS[0]}\nold\n{MARKS[1]}\n\nafter\n")
    generated.write(page, MARKS, "new block")
    assert page.read_text() == f"# title\n\n{MARKS[0]}\nnew block\n{MARKS[1]}\n\nafter\n"
    assert generated.block(page.read_text(), MARKS) == "new block"
    assert MARKS[0].startswith("<!-- begin table: python -m some.report DIR")


@pytest.mark.parametrize("text", ["no markers", f"{MARKS[0]}\nonly the start", f"{MARKS[1]}\nx\n{MARKS[0]}"])
def test_a_page_without_its_block_is_refused_and_left_as_it_was(tmp_path, text):
    page = tmp_path / "page.md"
    page.write_text(text)
    with pytest.raises(ValueError, match="page.md: no generated block"):
        generated.write(page, MARKS, "x")
    assert page.read_text() == text
