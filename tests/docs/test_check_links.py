#!/usr/bin/env python3
"""check_links.py finds what it claims to: each broken kind of link in a small tree fails it,
with the file, the line and the cause, and the good links of the same tree do not."""

import os
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import check_links  # noqa: E402

GOOD_README = """# Project

See [the guide](docs/guide.md), [its second part](docs/guide.md#the-second-part-again),
[the repeated heading](docs/guide.md#notes-1), [the id](docs/guide.md#kept-id),
[a folder](docs/), [this page](#project), [the licence](/LICENSE) and
<a href="docs/guide.md">HTML</a>. docs/guide.md names a page by its path.
An [outside page](https://example.org/missing.md) is not checked, nor code:
`[shown](docs/absent.md)`.

```sh
cat docs/absent.md   # [in a block](docs/absent.md)
```

[ref]: docs/guide.md
"""

GUIDE = """# The guide

## The second part, again!

## Notes

## Notes

<a id="kept-id"></a>
Back to the [README](../README.md#project).
"""


def write(root, relative, text):
    path = os.path.join(root, relative)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return path


class CheckLinks(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.root = self.tmp.name
        write(self.root, "README.md", GOOD_README)
        write(self.root, "docs/guide.md", GUIDE)
        write(self.root, "LICENSE", "BSD-3-Clause\n")

    def tearDown(self):
        self.tmp.cleanup()

    def problems(self):
        repo = check_links.Repository(self.root)
        return [p for f in check_links.default_files(repo.root) for p in check_links.check_file(repo, f)]

    def test_good_links_pass(self):
        self.assertEqual(self.problems(), [])
        self.assertEqual(check_links.main(["--root", self.root]), 0)

    def test_missing_file_fails_naming_file_and_line(self):
        write(self.root, "docs/extra.md", "# Extra\n\ntext\nsee [gone](missing.md)\n")
        problems = self.problems()
        self.assertEqual(len(problems), 1, problems)
        self.assertIn("docs/extra.md:4:", problems[0])
        self.assertIn("docs/missing.md", problems[0])
        self.assertEqual(check_links.main(["--root", self.root]), 1)

    def test_missing_anchor_fails(self):
        write(self.root, "docs/extra.md", "# Extra\n[part](guide.md#the-third-part)\n[own](#nothing)\n")
        problems = self.problems()
        self.assertEqual(len(problems), 2, problems)
        self.assertIn("#the-third-part", problems[0])
        self.assertIn("#nothing", problems[1])

    def test_named_page_that_does_not_exist_fails(self):
        write(self.root, "bench/RESULTS.md", "# Results\nAs `docs/deploy-slurm.md` says.\n")
        problems = self.problems()
        self.assertEqual(len(problems), 1, problems)
        self.assertIn("bench/RESULTS.md:2: names docs/deploy-slurm.md", problems[0])

    def test_link_out_of_the_repository_fails(self):
        write(self.root, "docs/extra.md", "[up](../../outside.md)\n")
        self.assertIn("leaves the repository", self.problems()[0])

    def test_in_a_git_checkout_an_ignored_file_is_not_there(self):
        """A fresh clone lacks what .gitignore keeps out, so a link to it is broken."""
        write(self.root, ".gitignore", "build/\n")
        write(self.root, "build/notes.md", "# Notes\n")
        write(self.root, "docs/extra.md", "[built](../build/notes.md)\n")
        subprocess.run(["git", "init", "-q", self.root], check=True)
        subprocess.run(["git", "-C", self.root, "add", "README.md", "docs", "LICENSE"], check=True)
        problems = self.problems()
        self.assertEqual(len(problems), 1, problems)
        self.assertIn("no file or folder build/notes.md", problems[0])


if __name__ == "__main__":
    unittest.main()
