#!/usr/bin/env python3
"""Checks that the citations of docs/reference.md can be followed.

docs/reference.md names, for each fact, the tests that check it, and code and
docs cite its sections by anchor ("docs/reference.md#decoding",
"reference.md#defects"). This script fails when
  - a test named in docs/reference.md (`Suite.Case`, or `Prefix/Suite.Case/*`
    for a parameterised one) is not defined by any TEST/TEST_P/TEST_F in tests/;
  - a file cites an anchor of docs/reference.md that the page does not define
    (`<a id="...">`).
Usage: check_reference_doc.py SOURCE_ROOT
"""

import os
import re
import sys


def read(path):
    with open(path, encoding="utf-8", errors="replace") as f:
        return f.read()


def defined_tests(root):
    names = set()
    pattern = re.compile(r"^\s*TEST(?:_P|_F)?\(\s*(\w+)\s*,\s*(\w+)\s*\)", re.M)
    for d, _, files in os.walk(os.path.join(root, "tests")):
        for n in files:
            if n.endswith((".cc", ".h")):
                for suite, case in pattern.findall(read(os.path.join(d, n))):
                    names.add(f"{suite}.{case}")
                    names.add(f"{suite}.DISABLED_{case}")
    return names


def main(argv):
    if len(argv) != 2:
        print("usage: check_reference_doc.py SOURCE_ROOT", file=sys.stderr)
        return 2
    root = argv[1]
    doc_path = os.path.join(root, "docs", "reference.md")
    doc = read(doc_path)
    problems = []

    tests = defined_tests(root)
    cited = set()
    for m in re.finditer(r"`(?:\w+/)?([A-Z]\w*\.[A-Z]\w*)(?:/\*)?`", doc):
        cited.add(m.group(1))
    for name in sorted(cited):
        if name not in tests:
            problems.append(f"docs/reference.md names the test {name}, which no TEST in tests/ defines")

    anchors = set(re.findall(r'<a id="([a-z0-9-]+)"></a>', doc))
    cite = re.compile(r"reference\.md#([A-Za-z0-9_-]+)")
    for d, dirs, files in os.walk(root):
        rel = os.path.relpath(d, root)
        if rel == ".":
            dirs[:] = [x for x in dirs if not (x.startswith("build") or x.startswith("."))]
        for n in files:
            if not n.endswith((".md", ".h", ".cc", ".cpp", ".py", ".txt", ".cmake")):
                continue
            path = os.path.join(d, n)
            for i, line in enumerate(read(path).splitlines(), 1):
                for a in cite.findall(line):
                    if a not in anchors:
                        problems.append(f"{os.path.relpath(path, root)}:{i}: cites docs/reference.md#{a}, "
                                        f"which the page does not define")

    for p in problems:
        print(p)
    if not problems:
        print(f"docs/reference.md: {len(cited)} named tests exist, every cited anchor of its "
              f"{len(anchors)} exists")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
