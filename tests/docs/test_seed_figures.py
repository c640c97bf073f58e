"""docs/results/seed_figures.csv, the seeds' own figures, transcribed from the papers: every row
is a number the paper printed, with a verbatim snippet around it that a reader can search the
paper for. Where the papers are at hand (``../shared/seeds`` beside the checkout), each snippet
is checked against its paper."""

from __future__ import annotations

import csv

import pytest
from conftest import REPO

TABLE = REPO / "docs" / "results" / "seed_figures.csv"
HEADER = ["seed", "where", "row", "column", "value", "text"]
SEEDS = REPO.parent / "shared" / "seeds"


def rows() -> list[dict[str, str]]:
    with open(TABLE, newline="") as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == HEADER
        return list(reader)


def test_every_row_is_a_number_inside_its_snippet():
    table = rows()
    assert {r["seed"] for r in table} >= {"000", "001", "002"}
    for r in table:
        float(r["value"])  # a number as printed
        assert r["value"] in r["text"], r
        assert r["where"] and r["row"] and r["column"], r
    keys = [(r["seed"], r["where"], r["row"], r["column"]) for r in table]
    assert len(set(keys)) == len(keys), "a figure is transcribed twice"


def test_tables_i_to_iii_of_seed_000_are_whole():
    counts: dict[str, int] = {}
    for r in rows():
        if r["seed"] == "000":
            counts[r["where"]] = counts.get(r["where"], 0) + 1
    # rows x columns of the paper's tables
    assert counts == {"Table I": 7 * 4, "Table II": 10 * 3, "Table III": 11 * 7}


@pytest.mark.skipif(not SEEDS.is_dir(), reason="the seed papers are not beside this checkout")
def test_every_snippet_is_in_its_paper():
    papers = {p.name[:3]: p.read_text() for p in SEEDS.glob("*.txt")}
    missing = [r for r in rows() if r["text"] not in papers[r["seed"]]]
    assert not missing, missing[:3]
