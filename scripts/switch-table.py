#!/usr/bin/env python3
"""The tables of the switch probe (trainer/examples/switch_probe.rs).

Reads one or more of its JSON files (one row per material) and prints, per
method, the mean FLIP and MSE change against box (the mean of the
materials' means, as the protocol averages), on how many materials it has
the lowest FLIP among the analytic filters and itself, and on how many it
is worse than box; then the per-material choice: the rough model on every
material whose level-1 footprint spread exceeds each threshold, the flat
model elsewhere.

    scripts/switch-table.py OUT.json [OUT2.json ...] [--material-spread=0.005,0.01]
"""
import json
import sys

PROBED = ("flat", "rough", "chosen")


def analytic(rows):
    """The analytic filters of the protocol: every method but the probe's own pyramids."""
    return [k for k in rows[0]["methods"] if k not in PROBED and not k.startswith("switch")]


def change(rows, method, key):
    """The mean of `key` over the materials for `method`, in % against box's."""
    mean = lambda m: sum(r["methods"][m][key] for r in rows) / len(rows)
    return 100 * (mean(method) / mean("box") - 1)


def lowest(rows, method):
    """Materials on which `method` has the lowest FLIP of the analytic filters and itself."""
    return sum(
        1 for r in rows
        if min(analytic(rows) + [method], key=lambda k: r["methods"][k]["flip"]) == method
    )


def main(args):
    thresholds = [0.005, 0.01, 0.02]
    files = []
    for a in args:
        if a.startswith("--material-spread="):
            thresholds = [float(t) for t in a.split("=", 1)[1].split(",")]
        else:
            files.append(a)
    rows = [r for f in files for r in json.load(open(f))]
    if not rows:
        sys.exit("switch-table.py: no materials in " + " ".join(files))
    print("| method | FLIP vs box | MSE vs box | lowest FLIP | worse than box |")
    print("|---|---|---|---|---|")
    for method in rows[0]["methods"]:
        worse = sum(1 for r in rows if r["methods"][method]["flip"] > r["methods"]["box"]["flip"])
        print(f"| {method} | {change(rows, method, 'flip'):+.2f} % | {change(rows, method, 'mse'):+.1f} % "
              f"| {lowest(rows, method)}/{len(rows)} | {worse} |")
    print()
    print("| per material: rough where the level-1 spread exceeds | FLIP vs box | MSE vs box | rough on | lowest FLIP |")
    print("|---|---|---|---|---|")
    for t in thresholds:
        chosen = [dict(r, methods=dict(r["methods"], chosen=r["methods"]["rough" if r["spread1"] > t else "flat"]))
                  for r in rows]
        on = sum(1 for r in rows if r["spread1"] > t)
        print(f"| {t} | {change(chosen, 'chosen', 'flip'):+.2f} % | {change(chosen, 'chosen', 'mse'):+.1f} % "
              f"| {on}/{len(rows)} | {lowest(chosen, 'chosen')}/{len(rows)} |")
    print()
    print("level-1 spread per material: " + " ".join(f"{r['spread1']:.4f}" for r in rows))


if __name__ == "__main__":
    main(sys.argv[1:])
