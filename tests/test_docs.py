"""The docs cannot go stale: every figure they show is made by docs/regenerate.py."""

from __future__ import annotations

import importlib.util
import re

from conftest import REPO


def _figures() -> dict[str, str]:
    spec = importlib.util.spec_from_file_location("regenerate", REPO / "docs" / "regenerate.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # defines FIGURES; main() runs only as a script
    return mod.FIGURES


def test_every_docs_figure_is_regenerated_by_the_script_and_present():
    made = _figures()
    pages = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
    linked = set()
    for page in pages:
        for target in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", page.read_text(encoding="utf-8")):
            assert target.startswith("figures/") or target.startswith("docs/figures/"), (
                page.name,
                target,
            )
            name = target.rsplit("/", 1)[1]
            assert name in made, f"{page.name} shows {name}, which docs/regenerate.py does not make"
            assert (REPO / "docs" / "figures" / name).is_file(), name
            linked.add(name)
    assert linked, "the docs show no figure"


def test_every_docs_page_is_linked_from_the_readme():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    for page in sorted((REPO / "docs").glob("*.md")):
        assert f"docs/{page.name}" in readme, page.name
    for link in re.findall(r"\]\((docs/[^)#]+)\)", readme):
        assert (REPO / link).exists(), link


def test_readme_first_screen_says_what_the_two_commands_and_the_tour():
    head = "\n".join((REPO / "README.md").read_text(encoding="utf-8").splitlines()[:50])
    assert "make demo" in head and "make test" in head
    assert "five-minute tour" in head.lower()
    assert "piezoid pipeline datasets/stack-a" in head
