"""The documentation's own promises (issue 30 item 5): every ``docs/...`` path that the README and the
docs pages cite exists, the index links resolve, the README stays short and names ``make test``, and the
generated reports stay out of git (docs/results/README.md)."""
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: pages other work is writing (docs/index.md links them ahead)
PLANNED: set[str] = set()
#: a path as the docs write one: docs/ then name characters, up to a space, quote or bracket
CITED = re.compile(r"(?<![\w/.-])docs/[\w./{},-]*[\w/}]")


def _pages() -> list[Path]:
    """README.md and every docs page but the lab notebook (kept verbatim, its paths are history)."""
    return [ROOT / "README.md", *sorted(p for p in (ROOT / "docs").rglob("*.md") if "notebook" not in p.parts)]


def _expand(path: str) -> list[str]:
    """``docs/results/speed/compare-caf-plus-0.9-{avx2-emulated,native}-epyc.txt`` -> both names."""
    m = re.search(r"\{([^}]*)\}", path)
    if not m:
        return [path]
    return [x for alt in m.group(1).split(",") for x in _expand(path[: m.start()] + alt + path[m.end():])]


@pytest.mark.parametrize("page", _pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_cited_docs_path_exists(page):
    missing = []
    for cited in CITED.findall(page.read_text()):
        for path in _expand(cited.rstrip(".,")):
            if path.rstrip("/") not in PLANNED and not (ROOT / path).exists():
                missing.append(path)
    assert not missing, f"{page.name} cites what is not there: {sorted(set(missing))}"


def test_the_index_links_every_page_and_each_link_resolves():
    index = (ROOT / "docs" / "index.md").read_text()
    links = set(re.findall(r"\]\(([^)#]+)\)", index))
    for link in links:
        assert f"docs/{link}".rstrip("/") in PLANNED or (ROOT / "docs" / link).exists(), link
    pages = {str(p.relative_to(ROOT / "docs")) for p in (ROOT / "docs").glob("*.md")} - {"index.md"}
    assert pages <= links, f"pages missing from docs/index.md: {sorted(pages - links)}"


def test_the_readme_is_short_and_names_the_test_command():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    assert "make test    # run the test suite" in readme  # CI calls make test
    assert "docs/index.md" in readme


def test_generated_reports_are_not_tracked():
    """docs/results/ keeps each report's Markdown and the speed measurements; `make reports` writes the rest."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    tracked = subprocess.run(["git", "ls-files", "docs/results"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.split()
    assert 0 < len(tracked) <= 80  # a bound on what is kept by hand (61 in 0.11): not a dump of a run
    generated = [p for p in tracked if p.endswith((".html", ".png", ".jpg", ".csv", ".json"))]
    assert not generated, generated[:5]
    assert "docs/results/README.md" in tracked
