"""Every result number in the README and in docs/results' prose links the table that holds it.

A *result number* is a decimal with two or more places (``0.582``, ``+0.052``, ``−0.027``) in a
paragraph of prose (code blocks and tables are not prose). Its paragraph must link at least one
*table*: a file under docs/results written by a command (a Markdown file whose first line is
``Made by `...` ``, as ``zoo compare --out`` and the benchmarks write them, or a CSV beside
one), and one of the linked tables must hold the number at the places the prose gives it
(``0.582`` is held by ``0.5823``). Pages of docs/results written before this rule were listed in
:data:`NOT_YET_TRACED` until each linked its tables; a listed page that passes is an error, so
the list only shrinks (it is empty now: every page is checked).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from conftest import REPO

RESULTS = REPO / "docs" / "results"
#: prose pages of docs/results whose numbers were transcribed by hand before issue 38 and do not
#: link their tables yet; empty since each page was traced (a number no table holds was reworded
#: or marked as from a run not kept in docs/results)
NOT_YET_TRACED: set[str] = set()
_NUMBER = re.compile(r"(?<![\w.])[-+−]?\d+\.\d{2,}(?![\w.])")
_LINK = re.compile(r"\]\(([^)\s#]+)")


def paragraphs(text: str) -> list[str]:
    """The prose paragraphs of a Markdown text: no fenced code, no table rows."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    out = []
    for block in re.split(r"\n\s*\n", text):
        lines = [ln for ln in block.splitlines() if not ln.lstrip().startswith("|")]
        if lines:
            out.append("\n".join(lines))
    return out


def value(token: str) -> float:
    return float(token.replace("−", "-").replace("+", ""))


def is_table(path: Path) -> bool:
    """A file a command wrote: a Markdown table whose first line names the command, or a CSV."""
    if not path.is_file() or RESULTS not in path.resolve().parents:
        return False
    if path.suffix == ".csv":
        return True
    return path.suffix == ".md" and path.read_text().startswith("Made by `")


def held(token: str, tables: list[Path]) -> bool:
    """Whether a number of one of ``tables`` rounds to ``token`` at its places."""
    places = len(token.split(".")[1])
    wanted = value(token)
    for table in tables:
        for cell in _NUMBER.findall(table.read_text()):
            if abs(round(value(cell), places) - wanted) < 0.5 * 10**-places + 1e-12:
                return True
            if abs(round(abs(value(cell)), places) - abs(wanted)) < 1e-12 and token[0] in "+−-":
                return True  # a signed difference written as its size with a sign
    return False


def untraced(page: Path) -> list[str]:
    """What in ``page``'s prose is not traceable: one line per paragraph at fault."""
    faults = []
    for paragraph in paragraphs(page.read_text()):
        numbers = _NUMBER.findall(paragraph)
        if not numbers:
            continue
        links = [(page.parent / link).resolve() for link in _LINK.findall(paragraph)]
        tables = [p for p in links if is_table(p)]
        head = " ".join(paragraph.split())[:70]
        if not tables:
            faults.append(f"{page.name}: '{head}...' links no table for {numbers[0]}")
            continue
        missing = [n for n in numbers if not held(n, tables)]
        if missing:
            names = ", ".join(p.name for p in tables)
            faults.append(f"{page.name}: '{head}...': {missing} in none of {names}")
    return faults


def prose_pages() -> list[Path]:
    return [REPO / "README.md", *sorted(p for p in RESULTS.glob("*.md") if not is_table(p))]


@pytest.mark.parametrize("page", prose_pages(), ids=lambda p: p.name)
def test_every_result_number_links_the_table_that_holds_it(page):
    faults = untraced(page)
    if page.name in NOT_YET_TRACED and page.parent == RESULTS:
        assert faults, f"{page.name} is traceable now: take it off NOT_YET_TRACED"
        pytest.skip(f"{page.name}: written before issue 38's rule ({len(faults)} untraced)")
    assert not faults, "\n".join(faults)


def test_the_check_finds_a_number_no_table_holds(tmp_path, monkeypatch):
    results = tmp_path / "docs" / "results"
    results.mkdir(parents=True)
    (results / "t.md").write_text("Made by `zoo compare x --out t`\n\n| a | 0.5823 (n=3) |\n")
    monkeypatch.setattr(f"{__name__}.RESULTS", results)
    page = tmp_path / "README.md"
    page.write_text("IoU 0.582 ([t](docs/results/t.md)).\n\nIoU 0.590 ([t](docs/results/t.md)).\n")
    (fault,) = untraced(page)
    assert "['0.590'] in none of t.md" in fault
    page.write_text("IoU 0.582, nothing linked.\n")
    assert "links no table for 0.582" in untraced(page)[0]


def claim_rows(page: Path) -> list[str]:
    """The rows of docs/results/claims.md's tables (one claim each; the header and rule rows
    left out)."""
    rows = [ln for ln in page.read_text().splitlines() if re.match(r"\|\s*\d{3}-\d{2}", ln)]
    return rows


def test_every_number_of_a_claim_is_held_by_a_table_its_row_links():
    page = RESULTS / "claims.md"
    rows = claim_rows(page)
    assert len(rows) > 50  # every claim of the four seeds, a row each
    faults = []
    for row in rows:
        tables = [p for p in ((RESULTS / link).resolve() for link in _LINK.findall(row))
                  if is_table(p)]  # fmt: skip
        missing = [n for n in _NUMBER.findall(row) if not held(n, tables)]
        if missing:
            faults.append(f"{row[:12]}: {missing} in none of {[p.name for p in tables]}")
    assert not faults, "\n".join(faults)
