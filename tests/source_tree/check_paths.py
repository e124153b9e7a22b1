#!/usr/bin/env python3
"""Fails if a tracked file names a path outside the source tree.

A plain `git clone` must build and pass its tests with nothing beside it, and a
user's checkout must not depend on the machine it was written on. This script
reads every tracked file (`git ls-files`; without git, every file under the root
except build*/ and .git/) and reports each line that names a path outside the
tree. Usage:

    check_paths.py SOURCE_ROOT     exit 0 when clean, 1 with one line per finding
    check_paths.py --self-test     plants each kind of finding in a temporary tree
                                   and checks that every plant is reported and
                                   that the clean lines are not

Which files are checked, and for what (the reason for each pattern is next to
it below):
  - code and scripts (CMake files, C++ sources, tests, benchmarks, fuzzers,
    tools, .ci, Python): every pattern;
  - documentation (*.md): the patterns that name the development machine
    (a sibling checkout, its workspace, the old compile definition); docs may
    show example commands writing to /tmp or a home folder.
  - data files (tests/data/reference, assets, images, models) are not read.

A line that must name such a path for a good reason (an output folder that is
never read, say) carries the marker `path-check: allow` and says why.
"""

import os
import re
import subprocess
import sys
import tempfile

ALLOW_MARKER = "path-check: allow"

# This file spells every pattern; it is the one file not checked.
SELF = "tests/source_tree/check_paths.py"

CODE_SUFFIXES = (".cc", ".h", ".cpp", ".hpp", ".c", ".cmake", ".py", ".sh", ".txt", ".json", ".yaml", ".in")
CODE_NAMES = ("CMakeLists.txt", "CMakePresets.json")
# Extension-less executables under these folders are scripts (tools/quickstart, .ci/run).
SCRIPT_DIRS = ("tools/", ".ci/", "bench/", "fuzz/", "tests/")
SKIP_PREFIXES = ("tests/data/reference/", "assets/", "docs/figures/", "tests/golden/", "tests/fuzz/")
DOC_SUFFIXES = (".md",)

# (name, compiled regex, why). Applied to code and scripts.
MACHINE_PATTERNS = [
    ("sibling shared folder", re.compile(r"\.\./shared\b"),
     "the folder beside the checkout where the tree was developed; a clone has "
     "nothing beside it, so whatever is read from there fails (the reference "
     "fixtures live in tests/data/)"),
    ("development workspace", re.compile(r"/work/(main|shared|briefs)\b"),
     "the development machine's checkout and the folders beside it; no other "
     "machine has them (other paths under /work, such as a pod's volume in a "
     "Kubernetes job file, are not the development machine's)"),
    ("old shared-dir definition", re.compile(r"CPSIM_SHARED"),
     "the compile definition that pointed tests at the sibling shared folder; "
     "tests use CPSIM_TEST_DATA_DIR (tests/data) instead"),
]
CODE_PATTERNS = [
    ("home folder", re.compile(r"(?<![\w.])(/home/|/root/|~/|\$HOME\b|\$\{HOME\})"),
     "a file in someone's home folder is on their machine only; data must come "
     "from the tree or from an argument"),
    ("/tmp as data", re.compile(r"(?<![\w.$}:-])/tmp/(?![\w.-]*XXX)"),
     "a fixed /tmp path is another run's leftover at best and absent on a clean "
     "machine; tests make their own temporary folders (a mktemp template "
     "/tmp/name.XXXXXX and a ${TMPDIR:-/tmp} default are not fixed paths)"),
    ("climb from the root", re.compile(
        r"(SOURCE_DIR|TEST_DATA_DIR)[)}\"'\s+/]*\.\.(?=[/\"'\s)]|$)"),
     "a path that starts at the source root (CMAKE_SOURCE_DIR, CPSIM_SOURCE_DIR, "
     "CPSIM_TEST_DATA_DIR is inside it) and then goes up leaves the tree; a "
     "script's own folder variable is covered by the depth rule below"),
]
# A run of "../" longer than the file's own depth climbs above the root when
# read relative to the file (tests/x/y.cc may go up 2, tools/z up 1).
CLIMB = re.compile(r"(?<![\w.])((?:\.\./)+\.\.|(?:\.\./)+)(?![\w.]*\.\.)")
CLIMB_WHY = ("more '..' steps than the file is deep: relative to the file this "
             "leaves the repository")


def tracked_files(root):
    try:
        out = subprocess.run(["git", "-C", root, "ls-files", "-z"], check=True,
                             capture_output=True).stdout.decode()
        files = [f for f in out.split("\0") if f]
        if files:
            return files
    except (OSError, subprocess.CalledProcessError):
        pass
    files = []
    for d, dirs, names in os.walk(root):
        rel = os.path.relpath(d, root)
        dirs[:] = [x for x in dirs if not (rel == "." and (x.startswith("build") or x == ".git"))]
        for n in names:
            files.append(os.path.normpath(os.path.join(rel, n)))
    return files


def kind_of(path, root):
    if path == SELF or path.startswith(SKIP_PREFIXES):
        return None
    base = os.path.basename(path)
    if base.endswith(DOC_SUFFIXES):
        return "doc"
    if base in CODE_NAMES or base.endswith(CODE_SUFFIXES):
        return "code"
    if path.startswith(SCRIPT_DIRS) and "." not in base:
        full = os.path.join(root, path)
        try:
            with open(full, "rb") as f:
                if f.read(2) == b"#!":
                    return "code"
        except OSError:
            return None
    return None


def check_line(path, line, kind):
    """Returns [(pattern name, why)] for one line."""
    if ALLOW_MARKER in line:
        return []
    found = [(n, w) for n, r, w in MACHINE_PATTERNS if r.search(line)]
    if kind == "code":
        found += [(n, w) for n, r, w in CODE_PATTERNS if r.search(line)]
        depth = path.count("/")
        for m in CLIMB.finditer(line):
            if m.group(1).count("..") > depth:
                found.append(("climb above the root", CLIMB_WHY))
                break
    return found


def check_tree(root):
    findings = []
    for path in tracked_files(root):
        kind = kind_of(path, root)
        if kind is None:
            continue
        try:
            with open(os.path.join(root, path), encoding="utf-8", errors="replace") as f:
                lines = f.readlines()
        except OSError:
            continue  # listed by git but deleted in the working tree
        for i, line in enumerate(lines, 1):
            for name, why in check_line(path, line, kind):
                findings.append(f"{path}:{i}: names a path outside the source tree ({name}: {why}): {line.strip()}")
    return findings


def self_test():
    # Each planted line must be reported; each clean line must not.
    # Strings are assembled so that this file does not contain them whole.
    sh, wk = "../" + "shared", "/" + "work/"
    planted = {
        "tests/a/plant_shared.cc": f'const char* k = CPSIM_SOURCE_DIR "/{sh}/reference";\n',
        "tests/a/plant_work.cc": f'ReadJsonFile("{wk}shared/reference/x.json");\n',
        "tools/plant_main": f'#!/bin/sh\ncp {wk}main/tests/data/x .\n',
        "tools/cluster/plant_climb": '#!/bin/sh\ncat "$(dirname "$0")/../../../data/x"\n',
        "cmake/plant_define.cmake": "add_compile_definitions(CPSIM_" "SHARED_DIR=x)\n",
        "bench/plant_home.cc": 'ReadHeadsNpy("/home/alice/heads");\n',
        "tools/plant_tmp": '#!/bin/sh\ncat /tmp/fixture.json\n',
        "CMakeLists.txt": 'set(DATA ${CMAKE_SOURCE_DIR}/../data)\n',
        "tests/plant_climb.cc": 'std::ifstream in("../../reference.json");\n',
        "README.md": f"see {sh}/tools/check\n",
    }
    clean = {
        "tests/a/clean.cc": 'const auto p = fs::path(CPSIM_TEST_DATA_DIR) / "reference";\n'
                            'std::ifstream in("../../data/onnx/probe.onnx");  // depth 2: stays inside\n'
                            'auto t = fs::temp_directory_path() / "cpsim-test";\n',
        "tools/clean": '#!/bin/sh\nhere=$(cd "$(dirname "$0")/.." && pwd)\n"$here/build/cpsim" run\n',
        "tools/allowed": '#!/bin/sh\necho > /tmp/log  # path-check: allow (a log written, never read)\n',
        "tools/cluster/job": '#!/bin/sh\nhere=$(cd "$(dirname "$0")" && pwd)\ncpsim="$here/../../build/cpsim"\n'
                             'tmp=$(mktemp -d /tmp/cpsim-job.XXXXXX)\nlog=${TMPDIR:-/tmp}/job.log\n',
        "tools/cluster/job.yaml": "# pod I renders into /work/shards/render-I (the pod's volume)\n",
        "docs/clean.md": "cpsim render --out /tmp/x  (docs may show output paths)\n",
        "tests/data/reference/data.json": f'{{"note": "{wk}"}}\n',
    }
    with tempfile.TemporaryDirectory(prefix="cpsim-path-check-") as d:
        for rel, text in {**planted, **clean}.items():
            os.makedirs(os.path.join(d, os.path.dirname(rel)), exist_ok=True)
            with open(os.path.join(d, rel), "w") as f:
                f.write(text)
        findings = check_tree(d)  # not a git repository: walks the tree
    bad = []
    for rel in planted:
        if not any(f.startswith(rel + ":") for f in findings):
            bad.append(f"self-test: the plant in {rel} was not reported")
    for rel in clean:
        for f in findings:
            if f.startswith(rel + ":"):
                bad.append(f"self-test: a clean line was reported: {f}")
    for b in bad:
        print(b)
    if not bad:
        print(f"self-test: all {len(planted)} plants reported, {len(clean)} clean files passed")
    return 1 if bad else 0


def main(argv):
    if len(argv) == 2 and argv[1] == "--self-test":
        return self_test()
    if len(argv) != 2 or not os.path.isdir(argv[1]):
        print("usage: check_paths.py SOURCE_ROOT | --self-test", file=sys.stderr)
        return 2
    findings = check_tree(argv[1])
    for f in findings:
        print(f)
    if not findings:
        print("no tracked file names a path outside the source tree")
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
