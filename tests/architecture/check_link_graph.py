"""Checks docs/architecture.md against the build's library link graph.

usage: check_link_graph.py [--self-test] [--not-built NAME]... LINK_GRAPH_TXT ARCHITECTURE_MD

LINK_GRAPH_TXT (written by tests/architecture/CMakeLists.txt at configure time)
has one line per cpsim library: "name: dep dep ...", its direct link
dependencies. The doc's table lists, per library, its cpsim and its external
dependencies. Checked: the same libraries; for each, exactly the same
dependencies (PUBLIC and PRIVATE alike; the policy targets cpsim_warnings and
cpsim_opt and pybind11's / Python's own targets are left out); no cycle; and
the pipeline libraries and the Python module do not reach the simulator,
Embree or assimp. Exit 0 when all hold, 1 with one line per difference.
--not-built NAME: a library the doc lists that this build leaves out (the Python
module without pybind11, or in sanitizer builds) is not an error.
--self-test plants errors in a table that matches the graph, and in the graph,
and exits 0 iff each is found.
"""
import re
import sys

POLICY = {"cpsim_warnings", "cpsim_opt"}
PIPELINE = {"cpsim_core", "cpsim_heads", "cpsim_decode", "cpsim_pose", "cpsim_eval", "cpsim_infer", "cpsim_calibrate",
            "cpsim_experiment", "cpsim_report", "cpsim_python"}
FORBIDDEN = {"cpsim_scene", "cpsim_render", "cpsim_dataset", "cpsim_jobs", "cpsim_cli", "embree", "assimp::assimp"}


def clean(dep):
    m = re.fullmatch(r"\$<LINK_ONLY:(.+)>", dep)
    return m.group(1) if m else dep


def parse_graph(text):
    graph = {}
    for line in text.splitlines():
        if not line.strip():
            continue
        name, _, deps = line.partition(":")
        deps = {clean(d) for d in deps.split()}
        graph[name.strip()] = {d for d in deps if d not in POLICY and not d.startswith(("pybind11::", "Python3::"))
                               and d != name.strip()}
    return graph


def parse_doc(text):
    table = {}
    for line in text.splitlines():
        m = re.match(r"\|\s*`(cpsim_[a-z_]+)`\s*\|", line)
        if not m:
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 4:
            continue

        def names(cell):
            cell = re.sub(r"\(.*?\)", "", cell)
            return {n.strip().strip("`") for n in cell.split(",") if n.strip() not in ("", "-")}

        table[m.group(1)] = names(cells[2]) | names(cells[3])
    return table


def reach(graph, start):
    seen, todo = set(), [start]
    while todo:
        for d in graph.get(todo.pop(), ()):
            if d not in seen:
                seen.add(d)
                todo.append(d)
    return seen


def check(graph, table, not_built=()):
    errors = []
    for lib in sorted(set(graph) - set(table)):
        errors.append("docs/architecture.md: library %s is missing from the table (links %s)"
                      % (lib, ", ".join(sorted(graph[lib])) or "nothing"))
    for lib in sorted(set(table) - set(graph) - set(not_built)):
        errors.append("docs/architecture.md: the table lists %s, which the build does not define" % lib)
    for lib in sorted(set(graph) & set(table)):
        missing, extra = graph[lib] - table[lib], table[lib] - graph[lib]
        if missing:
            errors.append("docs/architecture.md: %s also links %s" % (lib, ", ".join(sorted(missing))))
        if extra:
            errors.append("docs/architecture.md: %s does not link %s" % (lib, ", ".join(sorted(extra))))
    for lib in sorted(graph):
        if lib in reach(graph, lib):
            errors.append("link graph: %s depends on itself (a cycle)" % lib)
    for lib in sorted(PIPELINE & set(graph)):
        bad = reach(graph, lib) & FORBIDDEN
        if bad:
            errors.append("link graph: pipeline library %s reaches %s" % (lib, ", ".join(sorted(bad))))
    return errors


def self_test(graph_text, doc_text):
    graph = parse_graph(graph_text)
    if len(parse_doc(doc_text)) < 10 or len(graph) < 10:
        print("self-test: the doc's table or the link graph did not parse")
        return False
    table = {k: set(v) for k, v in graph.items()}  # a doc that matches the graph
    if check(graph, table):
        print("self-test: a matching doc was reported: %s" % check(graph, table))
        return False
    cases = []
    g = {k: set(v) for k, v in graph.items()}
    g["cpsim_infer"].add("cpsim_render")  # the pipeline reaching the renderer (and a doc difference)
    cases.append((g, table, ["reaches", "also links cpsim_render"]))
    t = {k: set(v) for k, v in table.items()}
    t["cpsim_decode"].discard("cpsim_heads")
    cases.append((graph, t, ["cpsim_decode also links cpsim_heads"]))
    t = {k: set(v) for k, v in table.items()}
    t.pop("cpsim_eval")
    cases.append((graph, t, ["cpsim_eval is missing"]))
    g = {k: set(v) for k, v in graph.items()}
    g["cpsim_core"].add("cpsim_heads")
    cases.append((g, table, ["a cycle"]))
    ok = True
    for g, t, expect in cases:
        errors = "\n".join(check(g, t))
        for e in expect:
            if e not in errors:
                print("self-test: planted error not found: %r in\n%s" % (e, errors))
                ok = False
    return ok


def main(argv):
    args = argv[1:]
    selftest = bool(args) and args[0] == "--self-test"
    if selftest:
        args = args[1:]
    not_built = []
    while len(args) >= 2 and args[0] == "--not-built":
        not_built.append(args[1])
        args = args[2:]
    if len(args) != 2:
        sys.exit(__doc__)
    with open(args[0]) as f:
        graph_text = f.read()
    with open(args[1]) as f:
        doc_text = f.read()
    if selftest:
        return 0 if self_test(graph_text, doc_text) else 1
    errors = check(parse_graph(graph_text), parse_doc(doc_text), not_built)
    for e in errors:
        print(e)
    if not errors:
        print("docs/architecture.md matches the link graph of %d libraries" % len(parse_graph(graph_text)))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
