"""docs/results.md cannot go stale: every generated table in it equals a fresh run's."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _generator():
    spec = importlib.util.spec_from_file_location("results_tables", DOCS / "results_tables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def generator():
    return _generator()


@pytest.fixture(scope="module")
def fresh(generator):
    return generator.measure()


def test_the_document_has_a_region_for_every_generated_table(generator, fresh):
    regions = generator.regions((DOCS / "results.md").read_text())
    assert set(regions) == set(fresh)


def test_every_generated_table_of_the_document_matches_a_fresh_run(generator, fresh):
    regions = generator.regions((DOCS / "results.md").read_text())
    stale = [name for name, table in fresh.items() if regions.get(name) != table]
    assert not stale, (
        f"docs/results.md is stale in {stale}: run `python docs/results_tables.py`\n"
        + "\n\n".join(f"{n}:\n{fresh[n]}" for n in stale)
    )


def test_render_refuses_a_document_without_the_region(generator):
    with pytest.raises(ValueError, match="no region"):
        generator.render("no markers here", {"levelling": "| a |"})
