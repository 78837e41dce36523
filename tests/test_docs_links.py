"""The documentation's references resolve: every relative markdown link and image in
README.md, CHANGELOG.md and docs/*.md names a file or folder of the repository (its
#anchor, if any, a heading of that file), and every script, study or benchmark they
name by path (scripts/..., studies/..., bench/...) exists - so a move that forgets a
document fails here. docs/status.md and CHANGELOG.md are history: the paths they name
may be gone (git keeps them), their links must still resolve."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / "README.md", REPO / "CHANGELOG.md"] + sorted((REPO / "docs").glob("*.md"))
HISTORY = {"status.md", "CHANGELOG.md"}
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
#: a path into scripts/, studies/ or bench/ (not after ':' - `git show <rev>:scripts/x.py` names a past file)
TOOL_PATH = re.compile(r"(?<![\w:/.-])((?:scripts|studies|bench)/[\w./-]*\w\.(?:py|sh|yaml))")


def _anchors(md: Path) -> set[str]:
    """GitHub's anchors of a markdown file's headings."""
    out = set()
    for line in md.read_text().splitlines():
        m = re.match(r"#+\s+(.*)", line)
        if m:
            text = re.sub(r"[^\w\- ]", "", m.group(1).strip().lower())
            out.add(text.replace(" ", "-"))
    return out


def _links(md: Path):
    text = re.sub(r"```.*?```", "", md.read_text(), flags=re.S)       # no links inside code blocks
    for target in LINK.findall(text):
        if re.match(r"[a-z]+://|mailto:", target):
            continue
        yield target


@pytest.mark.parametrize("md", [d for d in DOCS if d.exists()], ids=lambda p: p.relative_to(REPO).as_posix())
def test_every_relative_link_resolves(md):
    bad = []
    for target in _links(md):
        path, _, anchor = target.partition("#")
        dest = (md.parent / path).resolve() if path else md
        if not dest.exists():
            bad.append(target)
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            bad.append(f"{target} (no such heading)")
    assert not bad, f"{md.relative_to(REPO)}: {bad}"


@pytest.mark.parametrize("md", [d for d in DOCS if d.exists() and d.name not in HISTORY],
                         ids=lambda p: p.relative_to(REPO).as_posix())
def test_every_named_script_study_and_benchmark_exists(md):
    missing = sorted({p for p in TOOL_PATH.findall(md.read_text()) if not (REPO / p).exists()})
    assert not missing, f"{md.relative_to(REPO)} names {missing}"


def test_the_readme_is_an_entry_point():
    assert len((REPO / "README.md").read_text().splitlines()) <= 150
