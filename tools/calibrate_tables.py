"""Writes the validation tables of tools/calibrate-models into docs/calibration.md.

usage: calibrate_tables.py DOC WORK MODEL...

Reads WORK/<model>/ablate-{real,calibrated,typical,sweeps}/ablation.json (cpsim
ablate) and WORK/<model>/calibration.json (cpsim calibrate --report-json) and
replaces the text between the lines "<!-- calibrate-models:begin -->" and
"<!-- calibrate-models:end -->" of DOC. Targets: |dAP@0.5| <= 0.05 and mean 2D
error within 20% for every strategy, and the same ranking of strategies.
"""
import json
import os
import sys

BEGIN = "<!-- calibrate-models:begin -->"
END = "<!-- calibrate-models:end -->"
STRATEGIES = ["displacement", "heatmap", "distance", "sampling", "disp_heatmap"]
TITLES = {"displacement": "Displacement", "heatmap": "Heatmap", "distance": "Distance", "sampling": "Sampling",
          "disp_heatmap": "Disp.+Heatmap"}
PAPER2 = {"displacement": 0.7134, "heatmap": 0.6951, "distance": 0.7117, "sampling": 0.7170, "disp_heatmap": 0.7218}
DIMS = ["lifting", "predicted", "gt"]
DIMS_TITLES = {"lifting": "keypoint lifting", "predicted": "predicted dims", "gt": "ground-truth dims"}
PAPER3 = {"lifting": 0.6104, "predicted": 0.7218, "gt": 0.7694}  # Table III, mean column


def load(path):
    with open(path) as f:
        return json.load(f)


def metric(row, name):
    v = row["metrics"]["mean"].get(name)
    return v


def fmt(v, digits=3):
    return "n/a" if v is None else ("%.*f" % (digits, v))


def table2(ab):
    return {r["strategy"]: r for r in ab["table2"]}


def table3(ab):
    return {r["dims"]: r for r in ab["table3"]}


def ranking(rows):
    vals = [(metric(rows[s], "ap_iou_50") or 0.0, s) for s in STRATEGIES if s in rows]
    return [s for _, s in sorted(vals, key=lambda t: -t[0])]


def section(work, model):
    d = os.path.join(work, model)
    real, cal, typ = (load(os.path.join(d, "ablate-%s" % t, "ablation.json")) for t in ("real", "calibrated", "typical"))
    r2, c2, t2 = table2(real), table2(cal), table2(typ)
    out = ["### %s" % model, ""]
    out.append("Validation frames: %s." % real["protocol_line"].split("; ")[-1])
    out.append("")
    out.append("| strategy | AP@0.5 real | calibrated | dAP | typical | paper | 2D err real | calibrated | rel. diff | target |")
    out.append("|---|---|---|---|---|---|---|---|---|---|")
    worst_ap, worst_err, misses = 0.0, 0.0, []
    for s in STRATEGIES:
        if s not in r2:
            continue
        ar, ac, at = (metric(x[s], "ap_iou_50") for x in (r2, c2, t2))
        er, ec = (metric(x[s], "mean_error_2d") for x in (r2, c2))
        dap = None if ar is None or ac is None else ac - ar
        rel = None if er in (None, 0) or ec is None else (ec - er) / er
        ok = dap is not None and rel is not None and abs(dap) <= 0.05 and abs(rel) <= 0.2
        if not ok:
            misses.append(s)
        worst_ap = max(worst_ap, abs(dap or 0.0))
        worst_err = max(worst_err, abs(rel or 0.0))
        out.append("| %s | %s | %s | %+.3f | %s | %.4f | %s | %s | %s | %s |" % (
            TITLES[s], fmt(ar), fmt(ac), dap or 0.0, fmt(at), PAPER2[s], fmt(er, 4), fmt(ec, 4),
            "n/a" if rel is None else "%+.0f%%" % (100 * rel), "met" if ok else "**missed**"))
    out.append("")
    r3, c3, t3 = table3(real), table3(cal), table3(typ)
    out.append("| dims (Disp.+Heatmap) | AP@0.5 real | calibrated | dAP | typical | paper (mean) | dims error real | calibrated |")
    out.append("|---|---|---|---|---|---|---|---|")
    for dsrc in DIMS:
        if dsrc not in r3:
            continue
        ar, ac, at = (metric(x[dsrc], "ap_iou_50") for x in (r3, c3, t3))
        er, ec = (metric(x[dsrc], "mean_rel_dims_error") for x in (r3, c3))
        out.append("| %s | %s | %s | %+.3f | %s | %.4f | %s | %s |" % (
            DIMS_TITLES[dsrc], fmt(ar), fmt(ac), (ac or 0) - (ar or 0), fmt(at), PAPER3[dsrc], fmt(er), fmt(ec)))
    out.append("")
    rk_r, rk_c, rk_t = ranking(r2), ranking(c2), ranking(t2)
    out.append("Ranking by AP@0.5 (best first): real %s; calibrated %s; typical %s: the calibrated ranking is %s." % (
        " > ".join(TITLES[s] for s in rk_r), " > ".join(TITLES[s] for s in rk_c),
        " > ".join(TITLES[s] for s in rk_t), "the same" if rk_r == rk_c else "**not the same**"))
    out.append("")
    out.append("Largest |dAP@0.5| %.3f (target 0.05), largest relative 2D-error difference %.0f%% (target 20%%); "
               "target %s." % (worst_ap, 100 * worst_err,
                               "met for every strategy" if not misses else
                               "missed for " + ", ".join(TITLES[s] for s in misses)))
    out.append("")
    sweeps_path = os.path.join(d, "ablate-sweeps", "ablation.json")
    if os.path.exists(sweeps_path):
        sw = load(sweeps_path)
        out.append("Term ablation (calibrated preset, one term at a time, every other term calibrated: AP@0.5 with the "
                   "term switched off (level 0) and at c/2, c, 3c/2, 2c of its calibrated value c; the sweeps of "
                   "`cpsim ablate --heads synthetic:PRESET`; a term whose levels were clipped at its range shows n/a):")
        out.append("")
        out.append("| term | c | series | AP@0.5 at 0 (off) | c/2 | c | 3c/2 | 2c |")
        out.append("|---|---|---|---|---|---|---|---|")
        for s in sw["sweeps"]:
            levels = s["levels"]
            if len(levels) < 3 or levels[0] != 0:
                continue
            c_idx = 2 if len(levels) >= 5 else 1
            for k, name in enumerate(s["series"]):
                def ap(level_index):
                    try:
                        return s["runs"][level_index][k]["metrics"]["mean"]["ap_iou_50"]
                    except (IndexError, KeyError, TypeError):
                        return None
                if len(levels) == 5:
                    cells = [fmt(ap(i)) for i in range(5)]
                else:  # clipped at the range: the levels there are
                    cells = [fmt(ap(0))] + ["n/a"] * 4
                out.append("| `%s` | %s | %s | %s |" % (s["term"], "%.4g" % levels[c_idx], name, " | ".join(cells)))
        out.append("")
    calib = os.path.join(d, "calibration.json")
    if os.path.exists(calib):
        c = load(calib)
        differs = [x["name"] for x in c["diagnostics"] if x.get("differs")]
        if differs:
            out.append("Statistics of the real heads the model does not express (assets/models/%s.calibration.md): %s."
                       % (model, ", ".join("`%s`" % n for n in differs)))
            out.append("")
    return out


def main():
    doc, work, models = sys.argv[1], sys.argv[2], sys.argv[3:]
    text = open(doc).read()
    if BEGIN not in text or END not in text:
        sys.exit("calibrate_tables.py: %s has no %s ... %s markers" % (doc, BEGIN, END))
    body = []
    for m in models:
        body += section(work, m)
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    with open(doc, "w") as f:
        f.write(head + BEGIN + "\n" + "\n".join(body) + "\n" + END + tail)


if __name__ == "__main__":
    main()
