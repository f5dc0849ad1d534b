#!/usr/bin/env python3
"""The tet improvement table of run_benchmarks.sh (standard library only).

For every case and labelmesh run: the quality before and after the improvement, the time of
every improvement step (wall and CPU), and whether the targets hold; beside it CGAL Mesh_3's final
quality and the times of its phases (refine, then perturb and exude, its own improvement steps).

    improvement_table.py OUT THREADS RUN_CGAL CASES
    (as run_benchmarks.sh calls it: THREADS "1,2", RUN_CGAL 0/1, CASES "name|size" lines)
"""
import json
import math
import os
import sys

STEP = {"edge contraction": "contraction", "geometric flow": "flow",
        "sliver optimization": "slivers", "volume restoration": "volumes"}


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def fmt(x, digits=3):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if abs(x) >= 100:
        return f"{x:.0f}"
    return f"{x:.{digits}g}"


def figures(min_dih, p01_dih, min_lj, max_er):
    return " / ".join(fmt(v) for v in (min_dih, p01_dih, min_lj, max_er))


def labelmesh_cells(r):
    imp = r.get("improvement")
    q = r["quality"]["figures"]
    after = figures(q["min_dihedral"]["min"], q["min_dihedral"]["p01"], q["liu_joe"]["min"],
                    q["edge_ratio"]["max"])
    if not imp:
        return ["-", after, "-", "-", "-", "not improved"]
    b = imp["before"]
    before = figures(b["min_dihedral"], b["p01_dihedral"], b["min_liu_joe"], b["max_edge_ratio"])
    steps = ", ".join(f"{s['round']}:{STEP.get(s['name'], s['name'])} "
                      f"{s['seconds']:.2f}/{s.get('cpu_seconds', float('nan')):.2f}"
                      for s in imp["steps"])
    met = "yes" if imp.get("targets_met") else \
        "no: " + "; ".join(f"{m['target']} ({m['elements']} elements)" for m in imp.get("misses", []))
    return [before, after, met, fmt(imp["seconds"]), fmt(imp.get("cpu_seconds")), steps]


def cgal_cells(r):
    q = r["quality"]
    after = figures(q["min_dihedral"], q["p01_dihedral"], q["min_liu_joe"], q["max_edge_ratio"])
    phases = ", ".join(f"{p['name']} {p['seconds']:.2f}" +
                       (f"/{p['cpu_seconds']:.2f}" if "cpu_seconds" in p else "")
                       for p in r["phases"] if p["name"] not in ("domain", "read", "quality"))
    return ["-", after, "-", "-", "-", phases]


def main():
    out, threads, run_cgal, case_list = sys.argv[1], sys.argv[2].split(","), sys.argv[3] == "1", sys.argv[4]
    head = ["case", "S", "mesher", "before", "after", "targets met", "improvement wall s",
            "improvement CPU s", "steps (round:step wall/CPU s; CGAL: phase wall/CPU s)"]
    print("Tet improvement: min dihedral / p01 dihedral / min Liu-Joe / max edge ratio before and "
          "after it, and the time of each step\n")
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join("---" for _ in head) + "|")
    for line in case_list.splitlines():
        if not line:
            continue
        name, size = line.split("|")
        rows = []
        for t in threads:
            r = load(os.path.join(out, f"lm-{name}-t{t}.json"))
            rows.append((f"labelmesh ({t} thr)", labelmesh_cells(r) if r else ["failed"] + [""] * 5))
        if run_cgal:
            r = load(os.path.join(out, f"cgal-{name}.json"))
            rows.append(("CGAL Mesh_3", cgal_cells(r) if r else ["not run or failed"] + [""] * 5))
        for mesher, cells in rows:
            print("| " + " | ".join([name, size, mesher] + cells) + " |")
    print()


if __name__ == "__main__":
    main()
