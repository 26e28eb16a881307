#!/usr/bin/env python3
"""The quality tables of sdk/models/README.md, from a model's metadata.

matmip-train keeps its end-of-run protocol in the exported JSON
("validation", the last entry). This prints it as Markdown: per validation
set, every filter's FLIP / L1 / MSE x 1e-3 (mean of levels 1-5), the change
against box, on how many materials it has the lowest FLIP, and per level.

    scripts/model-tables.py sdk/models/mipnet-ggx.json
"""
import json
import os
import sys

TITLES = {
    "procedural": "classic procedural ({n}, seed 1001, 256^2)",
    "scan-like procedural": "scan-like procedural ({n}, seeds 1001..=1004, 256^2)",
    "materials": "game packs ({n} validation materials, 512^2)",
    "threejs": "photographed, true roughness ({n} threejs-materials validation sets, 512^2)",
}


def title(name, n):
    """The heading of a protocol group: procedural sets by name, data sets by folder."""
    if name in TITLES:
        return TITLES[name].format(n=n)
    parts = os.path.normpath(name).split(os.sep)
    key = "threejs" if "threejs" in parts else os.path.basename(name)
    return TITLES.get(key, name + " ({n})").format(n=n)


def triple(m):
    return f"{1e3 * m['flip']:.1f} / {1e3 * m['l1']:.2f} / {1e3 * m['mse']:.3f}"


def change(m, box):
    return " / ".join(f"{100 * (m[k] / box[k] - 1):+.1f}" for k in ("flip", "l1", "mse")) + " %"


def main(path):
    meta = json.load(open(path))
    last = meta["validation"][-1]
    print(f"protocol at step {last['step']}: FLIP / L1 / MSE x 1e-3, mean of levels 1-5, "
          "change against box, materials with the lowest FLIP\n")
    for name, group in last["protocol"]:
        methods = group["methods"]
        box = next(m for m in methods if m["method"] == "box")["mean"]
        levels = len(methods[0]["levels"])
        print(f"{title(name, group['materials'])}:\n")
        head = ["filter", "FLIP / L1 / MSE", "vs box (FLIP / L1 / MSE)", "lowest FLIP"]
        head += [f"level {k + 1}" for k in range(levels)]
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for m in methods:
            row = [m["method"], triple(m["mean"]), change(m["mean"], box),
                   f"{m['best_flip']}/{group['materials']}"]
            row += [triple(level) for level in m["levels"]]
            print("| " + " | ".join(row) + " |")
        print()


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: scripts/model-tables.py MODEL.json")
    main(sys.argv[1])
