"""Cost against accuracy from a saved run of ``benchmarks/engine.py``: one panel for PI
(rms error) and one for PI+DOB (limit-cycle amplitude error), each engine family a line.

    python benchmarks/engine.py > benchmarks/engine-DATE.txt
    python benchmarks/plot_engine.py benchmarks/engine-DATE.txt docs/speed_pareto.png
"""

from __future__ import annotations

import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROW = re.compile(r"^(tsmdob fixed|tsmdob adaptive|reduced plant|RK4 numba)(.*?)\s{2,}([\d.]+) ms\s+\S+\s+([\d.]+)\s+")
FAMILIES = {"tsmdob fixed": ("full plant, fixed step", "o-"), "tsmdob adaptive": ("full plant, adaptive", "s-"),
            "reduced plant": ("reduced plant", "^-"), "RK4 numba": ("explicit RK4 (numba)", "x")}


def parse(path):
    """{"PI+DOB" | "PI": {family: [(wall per simulated s in s, error %, label)]}} from a saved run."""
    tables, cur = {}, None
    for line in open(path, encoding="utf-8"):
        if line.startswith("== "):
            cur = tables.setdefault(line.split()[1], {})
            continue
        m = ROW.match(line)
        if cur is not None and m:
            fam, label, wall_ms, err = m.group(1), m.group(2).strip(), float(m.group(3)), float(m.group(4))
            cur.setdefault(fam, []).append((wall_ms / 1e3, err, label))
    return tables


def main(src, dst):
    tables = parse(src)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, (name, what) in zip(axes, (("PI", "rms error, % of the peak force"),
                                       ("PI+DOB", "limit-cycle amplitude error, % of the amplitude")), strict=True):
        for fam, pts in tables[name].items():
            label, style = FAMILIES[fam]
            pts = sorted(pts)
            ax.plot([p[0] for p in pts], [max(p[1], 1e-3) for p in pts], style, label=label, ms=5)
        ax.axvline(0.01, color="k", lw=0.8, ls="--")
        ax.text(0.0105, ax.get_ylim()[1] if ax.get_yscale() == "linear" else 1, " 100x real time", fontsize="x-small")
        ax.axhline(1.0, color="gray", lw=0.8, ls=":")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time per simulated second [s] (one core)")
        ax.set_ylabel(what)
        ax.set_title(f"{name}, reproduce scenario, f = 20", fontsize="small")
        ax.grid(True, which="both", lw=0.3)
    axes[0].legend(fontsize="x-small")
    fig.tight_layout()
    fig.savefig(dst, dpi=110)
    print(f"wrote {dst}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
