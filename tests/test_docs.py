"""The documents hold together: every link between the pages resolves. (The benchmark tables of
docs/performance.md are generated blocks, checked with every other block by
tests/test_committed_tables.py.)"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces as dashes."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def dead_links(pages: list[Path]) -> list[str]:
    """Relative links of ``pages`` to a file that does not exist or a heading it does not have."""
    dead = []
    for page in pages:
        text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+:", target):
                continue
            path, _, anchor = target.partition("#")
            linked = (page.parent / path).resolve() if path else page
            if not linked.exists():
                dead.append(f"{page.name}: {target} (no such file)")
            elif anchor and linked.suffix == ".md":
                headings = {_anchor(h) for h in re.findall(r"^#+ (.+)$", linked.read_text(), flags=re.M)}
                if anchor not in headings:
                    dead.append(f"{page.name}: {target} (no such heading)")
    return dead


def test_every_relative_link_of_the_documents_resolves(tmp_path: Path) -> None:
    """Links between the README, docs/ and experiments/ pages point at files that exist and at
    headings those files have (so moving a section cannot leave a dead link)."""
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "experiments").rglob("README.md"))]
    dead = dead_links(pages)
    assert not dead, "dead links:\n" + "\n".join(dead)
    page = tmp_path / "page.md"
    page.write_text("# At the study's episode counts (`grid=large`)\n\n[here](#at-the-studys-episode-counts-gridlarge), "
                    "[gone](moved.md), [nowhere](#no-such-part), [web](https://example.org)\n")
    assert dead_links([page]) == ["page.md: moved.md (no such file)", "page.md: #no-such-part (no such heading)"]
