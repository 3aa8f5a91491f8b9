"""The repository stands on its own: no tracked file refers to a document that a clone does not hold.

Checked over every text file that git tracks (binary files are skipped, and so is this file, which
names the patterns):

- no citation of the team's private restatement of the paper or of its style guide (the words
  the team's specification as a document or by section number, a style guide's idiom numbers):
  the models are in ``docs/models.md``;
- no path that leaves the repository (into the team's folder beside it, or its spec, data and
  tools folders), and no relative Markdown link whose target resolves outside its root;
- every relative Markdown link target exists in the repository, and an ``#anchor`` into a
  Markdown file names one of its headings (GitHub's anchor rule);
- every ``docs/models.md#anchor`` named anywhere (docstrings included) is a heading of that page.

Each test lists every offending ``file:line`` in its failure message.
"""

import re
import shutil
import subprocess
import unicodedata
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
THIS_FILE = Path(__file__).resolve().relative_to(ROOT).as_posix()

#: Suffixes that are never text (read as bytes, they would only be noise).
BINARY_SUFFIXES = {".png", ".jpg", ".jpeg", ".gif", ".pdf", ".npz", ".npy", ".ico", ".zip", ".gz", ".whl"}

#: (pattern, what it is) of references to documents the repository does not contain.
FORBIDDEN = [
    (re.compile(r"SPEC\s*§"), "cites a section of a specification the repository does not contain"),
    (re.compile(r"\bSPEC\b"), "names a specification document the repository does not contain"),
    (re.compile(r"STYLE\s+idioms?\b"), "cites a style guide the repository does not contain"),
    (re.compile(r"\.\./shared\b"), "a path that leaves the repository"),
    (re.compile(r"\bshared/(?:spec|data|tools)\b"), "a path into a folder outside the repository"),
]

#: Inline links and images ``[text](target "title")``, and reference definitions ``[id]: target``.
INLINE_LINK = re.compile(r"!?\[[^\]\n]*\]\(\s*<?([^)\s>]+)>?(?:\s+[\"'][^\"']*[\"'])?\s*\)")
REFERENCE_LINK = re.compile(r"^\s{0,3}\[[^\]\n]+\]:\s*<?(\S+?)>?(?:\s+[\"'(].*)?$", re.MULTILINE)
FENCE = re.compile(r"^(\s*)(`{3,}|~{3,})")
CODE_SPAN = re.compile(r"(`+)(?:(?!\1).)+?\1")
EXPLICIT_ANCHOR = re.compile(r"<a\s+(?:[^>]*\s)?(?:id|name)=[\"']([^\"']+)[\"']", re.IGNORECASE)
MODELS_ANCHOR = re.compile(r"docs/models\.md#([A-Za-z0-9_-]+)")


def _git_files() -> list[str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: the tracked files cannot be listed")
    listing = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    return [name for name in listing.decode().split("\0") if name]


@cache
def tracked_text_files() -> dict[str, str]:
    """Relative path → text of every tracked, existing, non-binary file except this one."""
    texts = {}
    for name in _git_files():
        path = ROOT / name
        if name == THIS_FILE or path.suffix.lower() in BINARY_SUFFIXES or not path.is_file():
            continue
        data = path.read_bytes()
        if b"\0" in data:
            continue
        try:
            texts[name] = data.decode("utf-8")
        except UnicodeDecodeError:
            continue
    return texts


def markdown_prose(text: str, *, drop_code_spans: bool = True) -> str:
    """The text with fenced code blocks blanked and code spans removed (line numbers kept)."""
    lines, fence = [], None
    for line in text.splitlines():
        match = FENCE.match(line)
        if fence is None and match:
            fence = match.group(2)[0] * 3
            lines.append("")
        elif fence is not None:
            if line.strip().startswith(fence):
                fence = None
            lines.append("")
        else:
            lines.append(CODE_SPAN.sub("", line) if drop_code_spans else line)
    return "\n".join(lines)


def github_anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces → hyphens."""
    text = re.sub(r"`|\*\*|__", "", heading.strip()).lower()
    kept = "".join(ch for ch in text if ch in " -_" or unicodedata.category(ch)[0] in "LNM")
    return kept.replace(" ", "-")


@cache
def anchors_of(relative_path: str) -> frozenset[str]:
    """The anchors of a Markdown file: its headings (duplicates numbered) and explicit ``<a id>``."""
    text = (ROOT / relative_path).read_text(encoding="utf-8")
    anchors, seen = set(EXPLICIT_ANCHOR.findall(text)), {}
    for line in markdown_prose(text, drop_code_spans=False).splitlines():
        match = re.match(r"^\s{0,3}#{1,6}\s+(.*?)\s*#*\s*$", line)
        if match:
            base = github_anchor(match.group(1))
            count = seen.get(base, 0)
            seen[base] = count + 1
            anchors.add(base if count == 0 else f"{base}-{count}")
    return frozenset(anchors)


def line_of(text: str, position: int) -> int:
    return text.count("\n", 0, position) + 1


def markdown_links(text: str):
    """``(line, target)`` of every inline link, image and reference definition outside code."""
    prose = markdown_prose(text)
    for pattern in (INLINE_LINK, REFERENCE_LINK):
        for match in pattern.finditer(prose):
            yield line_of(prose, match.start(1)), match.group(1)


def test_no_reference_to_documents_outside_the_repository():
    problems = []
    for name, text in sorted(tracked_text_files().items()):
        for number, line in enumerate(text.splitlines(), start=1):
            for pattern, why in FORBIDDEN:
                if pattern.search(line):
                    problems.append(f"{name}:{number}: {why}: {line.strip()[:140]}")
                    break
    assert not problems, f"{len(problems)} reference(s) to documents outside the repository:\n" + "\n".join(problems)


def test_relative_markdown_links_resolve_inside_the_repository():
    problems = []
    for name, text in sorted(tracked_text_files().items()):
        if not name.endswith(".md"):
            continue
        folder = (ROOT / name).parent
        for number, target in markdown_links(text):
            if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*:", target) or target.startswith("//"):
                continue  # a URL (https:, mailto:, ...): not a file of the repository
            path_part, _, anchor = target.partition("#")
            resolved = (folder / path_part).resolve() if path_part else (ROOT / name).resolve()
            where = f"{name}:{number}: [{target}]"
            if not resolved.is_relative_to(ROOT):
                problems.append(f"{where} leaves the repository")
            elif not resolved.exists():
                problems.append(f"{where} does not exist")
            elif anchor and resolved.suffix == ".md":
                relative = resolved.relative_to(ROOT).as_posix()
                if anchor not in anchors_of(relative):
                    problems.append(f"{where}: no heading of {relative} has the anchor #{anchor}")
    assert not problems, f"{len(problems)} broken relative link(s):\n" + "\n".join(problems)


def test_models_page_anchors_named_anywhere_exist():
    models = ROOT / "docs" / "models.md"
    assert models.is_file(), "docs/models.md, the statement of the models, is missing"
    anchors = anchors_of("docs/models.md")
    problems = []
    for name, text in sorted(tracked_text_files().items()):
        for match in MODELS_ANCHOR.finditer(text):
            if match.group(1) not in anchors:
                problems.append(f"{name}:{line_of(text, match.start())}: docs/models.md#{match.group(1)}")
    assert not problems, (
        f"{len(problems)} link(s) to a section docs/models.md does not have (its anchors: {sorted(anchors)}):\n"
        + "\n".join(problems)
    )


def test_the_checks_can_fail():
    """The patterns and the link rules catch what they must (and leave ordinary text alone)."""
    spec_word = "SP" + "EC"
    offending = [f"see {spec_word} §4", f"the {spec_word} says", "STYLE " + "idiom 5", "../" + "shared/spec/x.md"]
    assert all(any(p.search(line) for p, _ in FORBIDDEN) for line in offending)
    harmless = ["PartitionSpec('x')", "a spectral model", "the paper's eq. (22)", "docs/models.md#torques"]
    assert not any(p.search(line) for p, _ in FORBIDDEN for line in harmless)
    text = "[a](docs/x.md) ![b](../up.png 'title')\n```\n[c](ignored.md)\n```\n`[d](ignored.md)`\n[e]: ref.md\n"
    assert list(markdown_links(text)) == [(1, "docs/x.md"), (1, "../up.png"), (6, "ref.md")]
    assert github_anchor("Monte Carlo conventions") == "monte-carlo-conventions"
    assert github_anchor("Multi-output fusion (Monte Carlo issue, fifth session)") == (
        "multi-output-fusion-monte-carlo-issue-fifth-session"
    )
    assert github_anchor("`design_optimisation`") == "design_optimisation"
