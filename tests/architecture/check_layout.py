"""Checks the source layout rules of docs/architecture.md ("Rules the graph keeps").

usage: check_layout.py [--self-test] SOURCE_DIR

Rules, over the tracked C++ sources of SOURCE_DIR (every *.cc / *.h under
pipeline/, sim/ and python/):
  - no file in sim/cli is longer than 400 lines (the command layer holds only the
    subcommands and their option wiring);
  - no source under pipeline/ or python/ includes a sim/ header (the pipeline
    never depends on the simulator);
  - no function of pipeline/, sim/ or python/ is longer than 80 lines (from the
    line of its signature's opening brace to its closing brace; definitions
    whose braces start in column 0, as clang-format writes them).
Exit 0 when all hold, 1 with one line per violation (file:line, what).
--self-test plants one violation of each rule in memory and exits 0 iff each
is found and the real tree's check finds no false positive in a known-good
snippet.
"""
import os
import re
import sys

MAX_CLI_LINES = 400
MAX_FUNCTION_LINES = 80
ROOTS = ("pipeline", "sim", "python")
INCLUDE_SIM = re.compile(r'^\s*#\s*include\s+"sim/')
NOT_FUNCTION = re.compile(r"^(namespace|struct|class|enum|union|extern|template\s*<[^>]*>\s*(struct|class))\b")


def sources(root):
    for top in ROOTS:
        for dirpath, dirnames, filenames in os.walk(os.path.join(root, top)):
            dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
            for f in sorted(filenames):
                if f.endswith((".cc", ".h")):
                    path = os.path.join(dirpath, f)
                    yield os.path.relpath(path, root), path


def long_functions(lines, limit=MAX_FUNCTION_LINES):
    """(line, length, name) of each function definition starting in column 0 whose body
    (opening-brace line to closing-brace line) is longer than `limit` lines."""
    out = []
    i, n = 0, len(lines)
    while i < n:
        line = lines[i]
        if (not line or line[0].isspace() or line.startswith(("#", "//", "}")) or NOT_FUNCTION.match(line)
                or "(" not in line or "=" in line.split("(")[0]):
            i += 1
            continue
        # The signature may span several lines: its first line ending in '{' opens the body,
        # one ending in ';' first makes it a declaration.
        j, start = i, -1
        while j < n and j - i < 12:
            t = lines[j].split("//")[0].rstrip()
            if t.endswith(";") or (t.endswith("}") and "{" in t):
                break  # a declaration, or a function defined on one line
            if t.endswith("{"):
                start = j
                break
            j += 1
        if start < 0:
            i += 1
            continue
        end = start + 1
        while end < n and not lines[end].startswith("}"):
            end += 1
        length = end - start + 1
        if length > limit:
            name = line.split("(")[0].split()
            out.append((i + 1, length, name[-1] if name else line.strip()))
        i = end + 1
    return out


def check_file(rel, lines):
    errors = []
    if rel.startswith("sim/cli/") and len(lines) > MAX_CLI_LINES:
        errors.append("%s: %d lines; sim/cli files hold at most %d (move the logic into a library)"
                      % (rel, len(lines), MAX_CLI_LINES))
    if rel.startswith(("pipeline/", "python/")):
        for n, line in enumerate(lines, 1):
            if INCLUDE_SIM.match(line):
                errors.append("%s:%d: includes a sim/ header (%s); the pipeline never depends on the simulator"
                              % (rel, n, line.strip()))
    if rel.endswith(".cc"):
        for n, length, name in long_functions(lines):
            errors.append("%s:%d: function %s is %d lines (at most %d; split it along its seams)"
                          % (rel, n, name, length, MAX_FUNCTION_LINES))
    return errors


def self_test():
    ok = True
    body = ["  x += 1;"] * (MAX_FUNCTION_LINES + 5)
    cases = [
        ("sim/cli/cmd_big.cc", ["// x"] * (MAX_CLI_LINES + 1), "sim/cli files hold at most"),
        ("pipeline/eval/x.cc", ['#include "sim/render/renderer.h"'], "includes a sim/ header"),
        ("python/m.cc", ['  #include "sim/scene/sampler.h"'], "includes a sim/ header"),
        ("sim/scene/y.cc", ["int Long(int x,", "         int y) {"] + body + ["}"], "function Long is"),
        # A one-line function just before a long one: the long one is named.
        ("sim/scene/z.cc", ["int Short() { return 1; }", "int Longer(int x) {"] + body + ["}"],
         "z.cc:2: function Longer is"),
    ]
    for rel, lines, expect in cases:
        errors = "\n".join(check_file(rel, lines))
        if expect not in errors:
            print("self-test: planted violation not found in %s: %r (got %r)" % (rel, expect, errors))
            ok = False
    good = ["namespace cpsim {", "struct A {"] + body + ["};", "int Short() {", "  return 1;", "}",
                                                          "}  // namespace cpsim"]
    if check_file("pipeline/core/good.cc", good):
        print("self-test: a good file was reported: %s" % check_file("pipeline/core/good.cc", good))
        ok = False
    return ok


def main(argv):
    args = argv[1:]
    if args and args[0] == "--self-test":
        return 0 if self_test() else 1
    if len(args) != 1:
        sys.exit(__doc__)
    errors, files = [], 0
    for rel, path in sources(args[0]):
        with open(path, encoding="utf-8") as f:
            lines = f.read().split("\n")
        files += 1
        errors += check_file(rel, lines)
    for e in errors:
        print(e)
    if not errors:
        print("layout rules hold in %d files of %s" % (files, ", ".join(ROOTS)))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
