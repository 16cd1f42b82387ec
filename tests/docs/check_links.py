#!/usr/bin/env python3
"""Every relative link in the project's documentation resolves.

    tests/docs/check_links.py [--root DIR] [FILE.md ...]

Without files it reads README.md, docs/**/*.md, bench/*.md and tests/README.md under the
root (default: this checkout). A link resolves when its path names a file or folder of the
repository (tracked, or new and not ignored, when the root is a git checkout: a file that
only exists in a build tree is not in a fresh clone) and its #fragment, if any, names a
heading of the Markdown file it points to (GitHub's anchors: lower case, punctuation
dropped, spaces to hyphens, -1, -2, ... for repeated headings) or an explicit id.
Links inside code (fenced blocks, `spans`) are text, not links, and absolute URLs are left
to the reader. A Markdown file named by its path in the text (`docs/slurm.md`, in a code span
or not; not in fenced blocks) must exist too, from the root or from the naming file's folder. Prints one line per broken link (file:line) and exits 1 if there is any.
"""

import argparse
import os
import re
import subprocess
import sys
import urllib.parse

INLINE_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*(<[^>]*>|[^)\s]+)(?:\s+[\"'(][^)]*)?\)")
REFERENCE_DEF = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*(<[^>]*>|\S+)")
HTML_LINK = re.compile(r"<(?:a|img)\b[^>]*?\b(?:href|src)\s*=\s*[\"']([^\"']+)[\"']", re.I)
HTML_ID = re.compile(r"<[a-z]+\b[^>]*?\b(?:id|name)\s*=\s*[\"']([^\"']+)[\"']", re.I)
HEADING = re.compile(r"^\s{0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
FENCE = re.compile(r"^\s{0,3}(`{3,}|~{3,})")
SCHEME = re.compile(r"^[a-z][a-z0-9+.-]*:", re.I)
# A page named in the text rather than linked, as in "docs/slurm.md has the flags".
MENTION = re.compile(r"(?<![\w./:-])((?:\.\./)*[\w.-]+(?:/[\w.-]+)*/[\w.-]+\.md)\b(?![\w/-])")


def strip_code_spans(line):
    """The line with every `code span` blanked, so links shown as code are not checked."""
    return re.sub(r"(`+)(.+?)\1", lambda m: " " * len(m.group(0)), line)


def prose_lines(text):
    """(line number, line) of the text outside fenced code blocks."""
    fence = None
    for number, line in enumerate(text.splitlines(), 1):
        m = FENCE.match(line)
        if fence is None and m:
            fence = m.group(1)[0] * len(m.group(1))
            continue
        if fence is not None:
            if m and m.group(1).startswith(fence):
                fence = None
            continue
        yield number, line


def github_slug(heading):
    """The anchor GitHub gives a heading's text."""
    text = re.sub(r"<[^>]+>", "", heading)  # inline HTML
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link's text only
    text = text.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors_of(path):
    """Every anchor a Markdown file offers: its headings' slugs and explicit ids."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    anchors, seen = set(), {}
    for _, line in prose_lines(text):
        m = HEADING.match(line)
        if m:
            slug = github_slug(m.group(2))
            n = seen.get(slug, 0)
            seen[slug] = n + 1
            anchors.add(slug if n == 0 else f"{slug}-{n}")
        anchors.update(HTML_ID.findall(line))
    return anchors


def mentions_of(text):
    """(line number, path) of every Markdown file named by path in the prose or its code spans."""
    for number, line in prose_lines(text):
        line = INLINE_LINK.sub(" ", line)
        line = HTML_LINK.sub(" ", line)
        line = re.sub(r"[a-z][a-z0-9+.-]*://\S+", " ", line, flags=re.I)
        for m in MENTION.finditer(line):
            yield number, m.group(1)


def links_of(text):
    """(line number, target) of every link in the prose of a Markdown text."""
    for number, line in prose_lines(text):
        line = strip_code_spans(line)
        for m in INLINE_LINK.finditer(line):
            yield number, m.group(1)
        m = REFERENCE_DEF.match(line)
        if m:
            yield number, m.group(1)
        for target in HTML_LINK.findall(line):
            yield number, target


class Repository:
    """The files a fresh clone would hold: git's view when the root is a checkout."""

    def __init__(self, root):
        self.root = os.path.realpath(root)
        self.files = None
        try:
            listed = subprocess.run(
                ["git", "-C", self.root, "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                check=True, capture_output=True).stdout.decode("utf-8").split("\0")
            present = [p for p in listed if p and os.path.exists(os.path.join(self.root, p))]
            self.files = set(present)
            self.folders = {os.path.dirname(p) for p in present}
            for folder in list(self.folders):
                while folder:
                    folder = os.path.dirname(folder)
                    self.folders.add(folder)
        except (OSError, subprocess.CalledProcessError):
            pass  # not a git checkout: the file system decides

    def kind(self, relative):
        """'file', 'folder' or None for a path relative to the root."""
        relative = os.path.normpath(relative)
        if relative == ".":
            return "folder"
        if self.files is not None:
            if relative in self.files:
                return "file"
            return "folder" if relative in self.folders else None
        full = os.path.join(self.root, relative)
        return "file" if os.path.isfile(full) else "folder" if os.path.isdir(full) else None


def check_file(repo, path):
    """The broken links of one Markdown file, as 'file:line: message' lines."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    path = os.path.realpath(path)
    shown = os.path.relpath(path, repo.root)
    problems = []
    for number, raw in links_of(text):
        target = raw[1:-1] if raw.startswith("<") and raw.endswith(">") else raw
        if SCHEME.match(target) or target.startswith("//"):
            continue
        link_path, _, fragment = target.partition("#")
        link_path = urllib.parse.unquote(link_path.split("?", 1)[0])
        fragment = urllib.parse.unquote(fragment)
        if link_path.startswith("/"):
            relative = link_path.lstrip("/")
        elif link_path:
            relative = os.path.relpath(os.path.join(os.path.dirname(path), link_path),
                                       repo.root)
        else:
            relative = shown
        if relative == ".." or relative.startswith(".." + os.sep):
            problems.append(f"{shown}:{number}: link '{raw}' leaves the repository")
            continue
        kind = repo.kind(relative)
        if kind is None:
            problems.append(f"{shown}:{number}: link '{raw}': no file or folder {relative}")
            continue
        if fragment and kind == "file" and relative.endswith(".md"):
            if fragment not in anchors_of(os.path.join(repo.root, relative)):
                problems.append(f"{shown}:{number}: link '{raw}': {relative} has no heading "
                                f"or id with the anchor #{fragment}")
    for number, named in mentions_of(text):
        from_root = os.path.normpath(named)
        from_here = os.path.relpath(os.path.join(os.path.dirname(path), named), repo.root)
        if repo.kind(from_root) is None and repo.kind(from_here) is None:
            problems.append(f"{shown}:{number}: names {named}, which is not in the repository "
                            f"(neither from its root nor from {os.path.dirname(shown) or '.'})")
    return problems


def default_files(root):
    files = [os.path.join(root, "README.md"), os.path.join(root, "tests", "README.md")]
    for folder, recursive in (("docs", True), ("bench", False)):
        top = os.path.join(root, folder)
        for here, dirs, names in os.walk(top):
            files += [os.path.join(here, n) for n in sorted(names) if n.endswith(".md")]
            if not recursive:
                break
            dirs.sort()
    return [f for f in files if os.path.isfile(f)]


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=os.path.join(os.path.dirname(__file__), "..", ".."))
    parser.add_argument("files", nargs="*")
    args = parser.parse_args(argv)
    repo = Repository(args.root)
    files = [os.path.abspath(f) for f in args.files] or default_files(repo.root)
    if not files:
        print(f"check_links: no Markdown files under {repo.root}", file=sys.stderr)
        return 2
    problems = []
    for path in files:
        problems += check_file(repo, path)
    for p in problems:
        print(p)
    print(f"check_links: {len(files)} files, {len(problems)} broken links")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
