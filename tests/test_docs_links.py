"""Users have only the project: no product file points outside it, and every relative link of the
docs resolves.

* No file of the product (README, docs, the packages, tests, benchmarks, examples, pyproject.toml)
  mentions the team's working material outside the repository: a ``..``-relative folder of it, or
  the names the team uses for its specification and briefs (:data:`FORBIDDEN`).
* Every relative Markdown link ``[text](target)`` of ``README.md`` and ``docs/**/*.md`` (outside code)
  names an existing file or folder, and a ``#fragment`` names a heading of the target page (GitHub's
  anchors: lower case, punctuation dropped, spaces as hyphens).

Twins run both checks on seeded pages with a broken link, a wrong anchor and a forbidden mention.
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PRODUCT = ("README.md", "pyproject.toml", "docs", "harness", "cases", "solvers", "tests", "bench",
           "examples")
SUFFIXES = {".py", ".md", ".toml", ".txt", ".csv", ".cfg", ".ini", ".json"}
#: what must not appear (written in pieces so that this file does not contain them)
FORBIDDEN = [re.compile(p, re.I) for p in (r"\.\./" + "shared", "shared " + "spec", "shared " + "docs",
                                            "project " + "brief")]
_LINK = re.compile(r"(?<!!)\[[^\]\n]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
_FENCED = re.compile(r"(?ms)^```.*?^```")
_CODE = re.compile(r"`[^`\n]*`")


def product_files() -> list[Path]:
    out = []
    for top in PRODUCT:
        p = ROOT / top
        if p.is_file():
            out.append(p)
        elif p.is_dir():
            out += [f for f in p.rglob("*") if f.is_file() and f.suffix in SUFFIXES
                    and "__pycache__" not in f.parts and not any(x.startswith(".") for x in
                                                                 f.relative_to(ROOT).parts)]
    return sorted(out)


def forbidden_mentions(text: str) -> list[str]:
    return [m.group(0) for pat in FORBIDDEN for m in pat.finditer(text)]


def slug(heading: str) -> str:
    """GitHub's anchor of a heading."""
    h = heading.strip().lower().replace("`", "")
    h = re.sub(r"[^\w\- ]", "", h)
    return h.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    text = _FENCED.sub("", page.read_text())
    return {slug(m.group(1)) for m in re.finditer(r"(?m)^#{1,6}\s+(.*?)\s*#*\s*$", text)}


def links(text: str) -> list[str]:
    """The targets of the Markdown links of ``text``, outside code blocks and code spans."""
    return _LINK.findall(_CODE.sub("", _FENCED.sub("", text)))


def broken_links(page: Path) -> list[str]:
    bad = []
    for target in links(page.read_text()):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):      # http:, https:, mailto:
            continue
        path, _, frag = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            bad.append(f"{page.relative_to(ROOT) if page.is_relative_to(ROOT) else page}: "
                       f"{target} (no such file)")
        elif frag and dest.suffix == ".md" and frag not in anchors(dest):
            bad.append(f"{page.name}: {target} (no heading #{frag} in {dest.name})")
    return bad


def doc_pages() -> list[Path]:
    return [ROOT / "README.md"] + sorted((ROOT / "docs").rglob("*.md"))


def test_no_product_file_points_outside_the_project():
    files = product_files()
    assert len(files) > 50 and ROOT / "docs" / "method.md" in files
    found = [f"{f.relative_to(ROOT)}: {m!r}" for f in files for m in forbidden_mentions(
        f.read_text(errors="replace"))]
    assert found == []


def test_every_relative_link_resolves():
    pages = doc_pages()
    assert {"method.md", "extending.md", "usage.md", "crane.md", "excavator.md"} <= {p.name for p in pages}
    assert sum(len(links(p.read_text())) for p in pages) >= 15    # the check has links to check
    assert [b for p in pages for b in broken_links(p)] == []


def test_case_pages_are_linked_from_method():
    text = (ROOT / "docs" / "method.md").read_text()
    assert "(cases/crane.md)" in text and "(cases/excavator.md)" in text


# -- twins ------------------------------------------------------------------------------------------
def test_twin_broken_link_and_anchor_are_found(tmp_path):
    (tmp_path / "other.md").write_text("# Other page\n\n## A section\n")
    page = tmp_path / "page.md"
    page.write_text("[ok](other.md) [ok too](other.md#a-section) [here](#title)\n"
                    "# Title\n[gone](missing.md) [bad anchor](other.md#no-section)\n"
                    "`[in code](nowhere.md)` [web](https://example.org/x)\n"
                    "```\n[fenced](nowhere.md)\n```\n")
    bad = broken_links(page)
    assert len(bad) == 2 and "missing.md (no such file)" in bad[0] and "#no-section" in bad[1]


def test_twin_forbidden_mentions_are_found():
    seeded = "see " + "../" + "shared/docs/method.md and the " + "project " + "brief"
    assert len(forbidden_mentions(seeded)) == 2
    assert forbidden_mentions("shared by every solver; docs/method.md") == []


@pytest.mark.parametrize("heading, anchor", [("Conventions a user must know", "conventions-a-user-must-know"),
                                             ("4. The checking function `C(t)`", "4-the-checking-function-ct"),
                                             ("Output folders, interruptions and faults",
                                              "output-folders-interruptions-and-faults")])
def test_slug_is_githubs(heading, anchor):
    assert slug(heading) == anchor
