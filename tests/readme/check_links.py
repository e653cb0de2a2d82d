#!/usr/bin/env python3
"""The CTest docs_links: every link and file path in the repository's Markdown
files must name something a user of the repository has.

Checked in README.md, CONTRIBUTING.md, CHANGELOG.md and docs/**/*.md, outside
fenced code blocks:
- every Markdown link or image [text](target) that is not a URL: the target file
  or folder exists (relative to the Markdown file), and a #fragment names one of
  the target's headings (GitHub's anchors);
- every code span that looks like a repository path (`dir/file.ext`, `dir/`):
  it exists relative to the repository root, include/cotrack/, include/ or the
  Markdown file's folder (build outputs under build/ and out/ are skipped);
- no mention of files that only the developers had (the names in FORBIDDEN).

Usage: check_links.py <repository root>. Prints each problem as file:line and
exits with 1 if there is any.
"""
import pathlib
import re
import sys

FORBIDDEN = ("DESIGN.md", "STYLE.md", "/work/")
PATH_EXTENSIONS = ("hpp", "cpp", "h", "md", "py", "sh", "cmake", "txt", "json", "png", "in", "qp")
OUTPUT_PREFIXES = ("build/", "out/", "full/", "test_out/")
LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
CODE_SPAN = re.compile(r"`([^`\n]+)`")
PATH_LIKE = re.compile(r"^[A-Za-z0-9_.][A-Za-z0-9_./-]*$")


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link keeps its text
    text = re.sub(r"[^\w\- ]", "", text.strip().lower())
    return text.replace(" ", "-")


def prose_lines(path: pathlib.Path):
    """(line number, text) of the lines outside fenced code blocks."""
    fenced = False
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        if not fenced:
            yield number, line


def anchors(path: pathlib.Path) -> set:
    found, seen = set(), {}
    for _, line in prose_lines(path):
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        base = slug(m.group(1))
        count = seen.get(base, 0)
        seen[base] = count + 1
        found.add(base if count == 0 else f"{base}-{count}")
    return found


def main() -> int:
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()
    files = [root / n for n in ("README.md", "CONTRIBUTING.md", "CHANGELOG.md") if (root / n).exists()]
    files += sorted((root / "docs").rglob("*.md"))
    problems = []
    anchor_cache = {}

    def has_anchor(target: pathlib.Path, fragment: str) -> bool:
        if target not in anchor_cache:
            anchor_cache[target] = anchors(target)
        return fragment in anchor_cache[target]

    for md in files:
        where = md.relative_to(root)
        for number, line in prose_lines(md):
            for name in FORBIDDEN:
                if name in line:
                    problems.append(f"{where}:{number}: mentions {name}, which users do not have")
            for target in LINK.findall(line):
                if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # https:, mailto:
                    continue
                path_part, _, fragment = target.partition("#")
                resolved = (md.parent / path_part).resolve() if path_part else md
                if not resolved.exists() or root not in (resolved, *resolved.parents):
                    problems.append(f"{where}:{number}: link to {target}: no such file in the repository")
                elif fragment and resolved.suffix == ".md" and not has_anchor(resolved, fragment):
                    problems.append(f"{where}:{number}: link to {target}: no heading with that anchor")
            for span in CODE_SPAN.findall(line):
                if not PATH_LIKE.match(span) or "/" not in span or span.startswith(OUTPUT_PREFIXES):
                    continue
                if not (span.endswith("/") or span.rsplit(".", 1)[-1] in PATH_EXTENSIONS and "." in span):
                    continue
                bases = (root, root / "include" / "cotrack", root / "include", md.parent)
                if not any((base / span).exists() for base in bases):
                    problems.append(f"{where}:{number}: `{span}` is not a file or folder of the repository")
    for p in problems:
        print(p)
    print(f"docs_links: {len(files)} files checked, {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
