#!/usr/bin/env python3
"""The paper's Table 1 from `dgcs evaluate --json` files (bench/gpu_table1.sh names them
<model>-b<beta>-s<seed>.json; the baselines as rand.json and rand-data.json): per variant the mean and
the spread (sample standard deviation over the training seeds) of each metric, in the paper's
order of variants and columns, beside the paper's numbers. Precision and coverage are distances
(lower is better) in our metric (docs/factored.md), so only their directions compare with the
paper's, not their values.
  bench/table1_summary.py EVAL_DIR [--md OUT.md] [--json OUT.json]
"""
import glob
import json
import math
import os
import re
import sys

VARIANTS = [("joint", 0, "Big NN"), ("joint", 10, "Big NN + analytical"),
            ("factored", 0, "Structure NN"), ("factored", 10, "Structure NN + analytical")]
COLUMNS = [("seed_coverage", "seeds: coverage"), ("seed_precision", "seeds: precision"), ("error", "seeds: error"),
           ("solution_coverage", "solutions: coverage"), ("solution_precision", "solutions: precision"),
           ("success_rate", "success rate"), ("mode_coverage", "mode coverage")]
# Table 1 of the paper, in VARIANTS' order (its columns; no mode coverage there)
PAPER = {"seed_coverage": [0.81, 0.79, 0.60, 0.57], "seed_precision": [0.70, 0.53, 0.62, 0.47],
         "error": [8.38, 1.21, 8.09, 1.46], "solution_coverage": [0.58, 0.75, 0.41, 0.44],
         "solution_precision": [0.39, 0.41, 0.44, 0.28], "success_rate": [0.46, 0.43, 0.56, 0.78]}


def stats(values):
    v = [x for x in values if x is not None and math.isfinite(x)]
    if not v:
        return None, None, 0
    m = sum(v) / len(v)
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0
    return m, sd, len(v)


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    d = argv[1]
    md_out = argv[argv.index("--md") + 1] if "--md" in argv else None
    json_out = argv[argv.index("--json") + 1] if "--json" in argv else None
    runs = {}
    for f in sorted(glob.glob(os.path.join(d, "*.json"))):
        name = os.path.basename(f)[:-5]
        m = re.fullmatch(r"(joint|factored)-b([0-9.]+)-s([0-9]+)", name)
        key = (m.group(1), float(m.group(2))) if m else (name, 0.0) if name in ("rand", "rand-data") else None
        if key is None:
            continue
        try:
            j = json.load(open(f))
            j["mean"]
        except (OSError, ValueError, KeyError, TypeError) as e:
            print(f"table1_summary: {f}: not an evaluate JSON ({e}); left out", file=sys.stderr)
            continue
        runs.setdefault(key, []).append(j)
    if not runs:
        print(f"table1_summary: no <model>-b<beta>-s<seed>.json in {d}", file=sys.stderr)
        return 1
    rows = [(k, b, label) for k, b, label in VARIANTS] + [("rand-data", 0, "Rand Data (train solutions)"), ("rand", 0, "Rand (no model)")]
    table = []
    for k, b, label in rows:
        js = runs.get((k, float(b)), [])
        if not js:
            continue
        row = {"variant": label, "model": k, "beta": b, "seeds": len(js),
               "test_instances": js[0]["test_instances"], "samples_per_instance": js[0]["samples_per_instance"],
               "projector": js[0].get("projector"), "references": js[0]["mean"]["references"],
               "reference_scale": stats([j["mean"]["reference_scale"] for j in js])[0]}
        for c, _ in COLUMNS:
            m, sd, n = stats([j["mean"][c] for j in js])
            row[c] = {"mean": m, "sd": sd, "n": n}
        table.append(row)
    out = ["| variant | runs | " + " | ".join(t for _, t in COLUMNS) + " |",
           "|---|---|" + "---|" * len(COLUMNS)]
    for r in table:
        cells = []
        for c, _ in COLUMNS:
            v = r[c]
            cells.append("-" if v["mean"] is None else f"{v['mean']:.3f} +- {v['sd']:.3f}" if r["seeds"] > 1 else f"{v['mean']:.3f}")
        out.append(f"| {r['variant']} | {r['seeds']} | " + " | ".join(cells) + " |")
    out.append("")
    out.append("The paper's Table 1 (its distances, not ours):")
    out.append("")
    out.append("| variant | " + " | ".join(t for c, t in COLUMNS if c in PAPER) + " |")
    out.append("|---|" + "---|" * len(PAPER))
    for i, (_, _, label) in enumerate(VARIANTS):
        out.append(f"| {label} | " + " | ".join(f"{PAPER[c][i]:.2f}" for c, _ in COLUMNS if c in PAPER) + " |")
    if table:
        r0 = table[0]
        out.append("")
        scale = "-" if r0["reference_scale"] is None else f"{r0['reference_scale']:.3f}"
        out.append(f"{r0['test_instances']} test instances x {r0['samples_per_instance']} seeds, projector {r0['projector']}, "
                   f"{r0['references']} references in all (reference scale {scale}); mean +- sd over the "
                   f"training seeds.")
    text = "\n".join(out) + "\n"
    print(text, end="")
    if md_out:
        with open(md_out + ".tmp", "w") as f:
            f.write(text)
        os.replace(md_out + ".tmp", md_out)
    if json_out:
        with open(json_out + ".tmp", "w") as f:
            json.dump({"rows": table, "paper": PAPER}, f, indent=1)
        os.replace(json_out + ".tmp", json_out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
