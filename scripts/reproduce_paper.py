#!/usr/bin/env python3
"""Regenerate the paper's experiment (Sec. V, Tables IV-VI and the Sec. V-B sweeps) on simulated data.

One command:

    python3 scripts/reproduce_paper.py --out docs/results

simulates every (environment, seed) flight once with pcd_simulate into a temporary work
directory, runs every filter configuration through pcd_filter (--metrics, --map, --output-dir),
scores it with pcd_evaluate --json --map (voxels from the kept points and from the OctoMap, plus
the point level), averages over the seeds per environment and writes, next to the paper's own
numbers, Markdown and CSV tables:

    table_iv.md/.csv     per-stage timings (mean and max ms per scan)
    table_v.md/.csv      confusion matrices (TP FN FP TN)
    table_vi.md/.csv     accuracy, precision, recall, F1
    sensitivity.md/.csv  TPRF sweeps over K, beta, p_floor, tau_buffer and r_octree
    README.md            the exact command, date, machine, git commit and scan counts

Defaults are the paper's full configuration: 3 environments x 10 seeds, the Table III scan
counts, LIOR/ROR/TPRF at r = 0.5, 1.5, 2.5 m, r_octree = 1 m, K = 2, tau = 0.2 s (2 scans at
10 Hz), intensity threshold 10. Python 3 standard library only.

To add a filter (for example one that pcd_filter gains later), add one line to FILTERS.
"""

import argparse
import csv
import datetime
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile

from script_common import ROOT, write_summary
import time
from concurrent.futures import ThreadPoolExecutor

# --------------------------------------------------------------------------------------------
# Experiment definition (data).
# --------------------------------------------------------------------------------------------

# name -> (label in the tables, pcd_filter arguments besides --radius/--k/--octree-resolution).
# One line per filter; the runner takes its list from here (or from --filters).
FILTERS = {
    "lior": ("LIOR", ["--filter", "lior", "--intensity-threshold", "10"]),
    "ror": ("ROR", ["--filter", "ror"]),
    "tprf": ("Ours (TPRF)", ["--filter", "tprf", "--buffer-scans", "2"]),
    # "dror": ("DROR", ["--filter", "dror"]),   # e.g. when pcd_filter offers it
}
DEFAULT_FILTERS = ["lior", "ror", "tprf"]
RADII = [0.5, 1.5, 2.5]
K = 2
OCTREE_RESOLUTION = 1.0
TABLE3_SCANS = {1: 1160, 2: 1060, 3: 1180}

# Sec. V-B sweeps of the TPRF around its defaults (r = 1.5 m, K = 2, beta = 0.15 r,
# p_floor = 0.02, tau = 0.2 s -> 2 scans at 10 Hz, r_octree = 1 m). One parameter at a time.
SWEEP_RADIUS = 1.5
SWEEPS = [
    # (parameter, shown value, extra pcd_filter args, evaluation resolution)
    ("K", "2", ["--k", "2"], 1.0),
    ("K", "3", ["--k", "3"], 1.0),
    ("K", "4", ["--k", "4"], 1.0),
    ("K", "5", ["--k", "5"], 1.0),
    ("beta", "0", ["--beta", "0"], 1.0),
    ("beta", "0.10r", ["--beta", "%g" % (0.10 * SWEEP_RADIUS)], 1.0),
    ("beta", "0.15r", ["--beta", "%g" % (0.15 * SWEEP_RADIUS)], 1.0),
    ("beta", "0.20r", ["--beta", "%g" % (0.20 * SWEEP_RADIUS)], 1.0),
    ("beta", "0.50r", ["--beta", "%g" % (0.50 * SWEEP_RADIUS)], 1.0),
    ("p_floor", "0", ["--p-floor", "0"], 1.0),
    ("p_floor", "0.02", ["--p-floor", "0.02"], 1.0),
    ("p_floor", "0.05", ["--p-floor", "0.05"], 1.0),
    ("tau_buffer", "0.1 s", ["--buffer-scans", "1"], 1.0),
    ("tau_buffer", "0.2 s", ["--buffer-scans", "2"], 1.0),
    ("tau_buffer", "0.3 s", ["--buffer-scans", "3"], 1.0),
    ("tau_buffer", "0.5 s", ["--buffer-scans", "5"], 1.0),
    ("r_octree", "0.5 m", ["--octree-resolution", "0.5"], 0.5),
    ("r_octree", "1.0 m", ["--octree-resolution", "1"], 1.0),
    ("r_octree", "2.0 m", ["--octree-resolution", "2"], 2.0),
]
SWEEP_BASE = {"--k": "2", "--beta": "%g" % (0.15 * SWEEP_RADIUS), "--p-floor": "0.02",
              "--buffer-scans": "2", "--octree-resolution": "1"}

# --------------------------------------------------------------------------------------------
# The paper's numbers (Boulajoul, Lussier Desbiens, Ferland), copied from Tables IV-VI.
# --------------------------------------------------------------------------------------------

STAGES = [
    ("transient_buffer_construction", "Transient Buffer Construction (ms)"),
    ("transient_buffer_update", "Transient Buffer Update (ms)"),
    ("radius_neighbor_search", "Radius Neighbor Search (ms)"),
    ("global_map_update", "Global Map Update (ms)"),
    ("total_map_update", "Total Map Update (ms)"),
    ("total_iteration", "Total Iteration (ms)"),
]
MAX_ROW = "Max Total Iteration (ms)"
NA = None

# PAPER_IV[env][filter] = rows (the 6 stages then max total iteration), each [r0.5, r1.5, r2.5].
# The paper's LIOR/ROR rows put N/A first and shift the numbers right; the text (LIOR has no
# radius search; ROR's search takes 479.94-524.54 ms at r = 1.5) fixes the alignment used here.
PAPER_IV = {
    1: {
        "lior": [[NA] * 3, [NA] * 3, [NA] * 3, [1.46, 1.47, 1.51], [1.46, 1.47, 1.51],
                 [1.46, 1.47, 1.51], [6.43, 8.80, 5.27]],
        "ror": [[NA] * 3, [NA] * 3, [559.78, 506.26, 460.99], [1.13, 1.29, 1.36], [1.13, 1.29, 1.36],
                [560.09, 507.55, 462.35], [807.20, 706.06, 622.61]],
        "tprf": [[0.24, 0.24, 0.24], [0.18, 0.18, 0.17], [22.79, 22.40, 22.73], [2.77, 2.67, 2.84],
                 [2.95, 2.85, 3.01], [25.98, 25.49, 25.98], [80.00, 81.42, 74.83]],
    },
    2: {
        "lior": [[NA] * 3, [NA] * 3, [NA] * 3, [1.36, 1.35, 1.41], [1.36, 1.35, 1.41],
                 [1.36, 1.35, 1.41], [4.46, 5.72, 4.85]],
        "ror": [[NA] * 3, [NA] * 3, [529.97, 478.73, 470.91], [1.09, 1.21, 1.27], [1.09, 1.21, 1.27],
                [531.07, 479.94, 472.54], [673.00, 644.73, 561.40]],
        "tprf": [[0.22, 0.22, 0.22], [0.14, 0.14, 0.14], [19.50, 19.60, 18.94], [2.52, 2.44, 2.38],
                 [2.67, 2.58, 2.52], [22.38, 22.40, 21.68], [60.50, 73.30, 65.16]],
    },
    3: {
        "lior": [[NA] * 3, [NA] * 3, [NA] * 3, [1.16, 1.06, 1.13], [1.16, 1.06, 1.13],
                 [1.16, 1.06, 1.13], [2.51, 5.06, 5.16]],
        "ror": [[NA] * 3, [NA] * 3, [601.51, 523.43, 491.40], [1.06, 1.11, 1.74], [1.06, 1.11, 1.74],
                [602.57, 524.54, 492.62], [699.59, 628.75, 586.94]],
        "tprf": [[0.24, 0.24, 0.23], [0.17, 0.17, 0.16], [22.00, 21.75, 22.26], [2.34, 2.31, 2.48],
                 [2.51, 2.47, 2.71], [24.75, 24.60, 25.13], [70.96, 72.27, 69.59]],
    },
}

# PAPER_V[env][filter] = {cell: [r0.5, r1.5, r2.5]} (voxel level, averages over 10 tests).
PAPER_V = {
    1: {
        "lior": {"tp": [4, 1, 0], "fn": [142, 145, 146], "fp": [59, 21, 41],
                 "tn": [1048371, 1048409, 1048389]},
        "ror": {"tp": [146, 142, 142], "fn": [0, 4, 4], "fp": [709, 596, 254],
                "tn": [1047721, 1047834, 1048176]},
        "tprf": {"tp": [141, 143, 145], "fn": [5, 3, 1], "fp": [25, 12, 3],
                 "tn": [1048405, 1048418, 1048427]},
    },
    2: {
        "lior": {"tp": [1, 0, 3], "fn": [31, 32, 29], "fp": [186750, 239223, 221056],
                 "tn": [703820, 651347, 669514]},
        "ror": {"tp": [32, 32, 32], "fn": [0, 0, 0], "fp": [186520, 121561, 172560],
                "tn": [704050, 769009, 718010]},
        "tprf": {"tp": [32, 32, 32], "fn": [0, 0, 0], "fp": [26, 17, 19],
                 "tn": [890544, 890553, 890551]},
    },
    3: {
        "lior": {"tp": [0, 1, 1], "fn": [39, 38, 38], "fp": [786, 1651, 875],
                 "tn": [920424, 919559, 920335]},
        "ror": {"tp": [38, 38, 38], "fn": [1, 1, 1], "fp": [671, 586, 637],
                "tn": [920539, 920624, 920573]},
        "tprf": {"tp": [37, 37, 38], "fn": [2, 2, 1], "fp": [7, 13, 11],
                 "tn": [921203, 921197, 921199]},
    },
}

# PAPER_VI[env][filter] = {metric: [r0.5, r1.5, r2.5]} in percent.
PAPER_VI = {
    1: {
        "lior": {"accuracy": [99.98, 99.98, 99.98], "precision": [6.35, 4.55, 0.00],
                 "recall": [2.74, 0.68, 0.00], "f1": [3.94, 1.31, 0.00]},
        "ror": {"accuracy": [99.93, 99.94, 99.96], "precision": [17.06, 19.23, 35.85],
                "recall": [100.00, 97.26, 97.26], "f1": [29.17, 32.13, 52.46]},
        "tprf": {"accuracy": [99.98, 99.98, 99.98], "precision": [84.43, 92.27, 98.00],
                 "recall": [96.58, 97.95, 99.32], "f1": [89.99, 95.00, 98.65]},
    },
    2: {
        "lior": {"accuracy": [79.03, 73.09, 75.06], "precision": [0.00, 0.00, 0.00],
                 "recall": [3.13, 0.00, 9.38], "f1": [0.06, 0.00, 0.00]},
        "ror": {"accuracy": [79.05, 86.32, 80.49], "precision": [0.02, 0.03, 0.02],
                "recall": [100.00, 100.00, 100.00], "f1": [0.05, 0.05, 0.05]},
        "tprf": {"accuracy": [99.99, 99.99, 99.99], "precision": [55.17, 65.31, 62.75],
                 "recall": [100.00, 100.00, 100.00], "f1": [71.09, 79.01, 77.14]},
    },
    3: {
        "lior": {"accuracy": [99.91, 99.82, 99.90], "precision": [0.00, 0.06, 0.11],
                 "recall": [0.00, 2.56, 2.56], "f1": [0.00, 0.11, 0.21]},
        "ror": {"accuracy": [99.92, 99.93, 99.92], "precision": [5.36, 6.09, 5.63],
                "recall": [97.44, 97.44, 97.44], "f1": [10.16, 11.42, 10.66]},
        "tprf": {"accuracy": [99.99, 99.99, 99.99], "precision": [84.09, 74.00, 77.08],
                 "recall": [94.87, 94.87, 97.44], "f1": [89.25, 83.15, 86.00]},
    },
}
PAPER_SWEEP_NOTE = ("The paper gives the sweeps only qualitatively, except beta: F1 averaged over "
                    "the three environments peaks at beta = 0.15 r (85.7), 84.9 at 0.10 r, 84.5 at "
                    "0.20 r (Sec. V-B).")
PAPER_SWEEP_F1 = {("beta", "0.10r"): 84.9, ("beta", "0.15r"): 85.7, ("beta", "0.20r"): 84.5}

CELLS = ["tp", "fn", "fp", "tn"]
METRICS = ["accuracy", "precision", "recall", "f1"]
LEVELS = [("voxel", "voxels from the kept points"), ("voxel_map", "voxels from the OctoMap"),
          ("point", "points")]


def paper_index(radius):
    for i, r in enumerate(RADII):
        if abs(r - radius) < 1e-9:
            return i
    return None


# --------------------------------------------------------------------------------------------
# Running the tools.
# --------------------------------------------------------------------------------------------

def run(cmd, log):
    """Run a command; raise with its stderr on failure."""
    t0 = time.time()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True)
    if log:
        log("  %.1fs  %s" % (time.time() - t0, " ".join(cmd)))
    if p.returncode != 0:
        raise RuntimeError("command failed (%d): %s\n%s" % (p.returncode, " ".join(cmd), p.stderr.strip()))
    if "warning" in p.stderr:
        print("%s: %s" % (os.path.basename(cmd[0]), p.stderr.strip()), file=sys.stderr)
    return p.stdout


def find_tool(build, name):
    for cand in (os.path.join(build, "apps", name), os.path.join(build, name)):
        if os.path.isfile(cand) and os.access(cand, os.X_OK):
            return cand
    found = shutil.which(name)
    if found:
        return found
    sys.exit("reproduce_paper.py: %s not found under %s/apps (build it: cmake --build %s)" % (name, build, build))


class Runner:
    def __init__(self, args):
        self.args = args
        self.sim = find_tool(args.build, "pcd_simulate")
        self.filt = find_tool(args.build, "pcd_filter")
        self.evaluate = find_tool(args.build, "pcd_evaluate")
        self.log = (lambda s: print(s, flush=True)) if args.verbose else None

    def simulate(self, env, seed, scans, out):
        cmd = [self.sim, "--env", str(env), "--seed", str(seed), "-o", out, "-q", "--threads", str(self.args.sim_threads)]
        if scans:
            cmd += ["--scans", str(scans)]
        run(cmd, self.log)
        with open(os.path.join(out, "manifest.json")) as f:
            return json.load(f)

    def filter_and_score(self, raw, work, tag, filter_args, resolution):
        """pcd_filter + pcd_evaluate of one configuration; returns {metrics, eval}."""
        out_dir = os.path.join(work, tag)
        metrics = os.path.join(work, tag + ".metrics.json")
        bt = os.path.join(work, tag + ".bt")
        run([self.filt, raw, "-q", "--metrics", metrics, "--map", bt, "--output-dir", out_dir] + filter_args, self.log)
        ev = json.loads(run([self.evaluate, "--raw", raw, "--filtered", out_dir, "--resolution", "%g" % resolution,
                             "--map", bt, "--json"], self.log))
        with open(metrics) as f:
            m = json.load(f)
        shutil.rmtree(out_dir, ignore_errors=True)
        for p in (metrics, bt):
            try:
                os.remove(p)
            except OSError:
                pass
        return {"metrics": m, "eval": ev}


def main_configs(filters):
    """(key, filter, radius, pcd_filter args, resolution) of Tables IV-VI."""
    out = []
    for name in filters:
        label, fargs = FILTERS[name]
        for r in RADII_RUN:
            args = merge_args(["--k", str(K), "--octree-resolution", "%g" % OCTREE_RESOLUTION],
                          fargs + ["--radius", "%g" % r])
            out.append((("main", name, r), name, r, args, OCTREE_RESOLUTION))
    return out


def merge_args(base, extra):
    """pcd_filter options \a base overridden by \a extra (both flat [--opt, value, ...] lists)."""
    out, seen = [], {}
    for lst in (base, extra):
        for i in range(0, len(lst), 2):
            opt, val = lst[i], lst[i + 1]
            if opt in seen:
                out[seen[opt] + 1] = val
            else:
                seen[opt] = len(out)
                out += [opt, val]
    return out


def sweep_configs(params=None):
    base = FILTERS["tprf"][1] + ["--radius", "%g" % SWEEP_RADIUS]
    for k in sorted(SWEEP_BASE):
        base = merge_args(base, [k, SWEEP_BASE[k]])
    return [(("sweep", param, value), param, value, merge_args(base, extra), res)
            for param, value, extra, res in SWEEPS if params is None or param in params]


def canonical(args, res):
    """Key identifying a run, so identical configurations are run once."""
    pairs = {}
    i = 0
    while i < len(args):
        pairs[args[i]] = args[i + 1] if i + 1 < len(args) else ""
        i += 2
    if pairs.get("--filter") == "tprf" and "--beta" not in pairs:
        pairs["--beta"] = "%g" % (0.15 * float(pairs.get("--radius", "1.5")))
    pairs.setdefault("--k", "2")
    pairs.setdefault("--octree-resolution", "1")
    pairs.setdefault("--buffer-scans", "2")
    pairs.setdefault("--p-floor", "0.02")
    norm = {}
    for k, v in pairs.items():
        try:
            v = "%g" % float(v)
        except ValueError:
            pass
        norm[k] = v
    if norm.get("--filter") != "tprf":
        for k in ("--beta", "--p-floor", "--buffer-scans"):
            norm.pop(k, None)
    return (tuple(sorted(norm.items())), "%g" % res)


# --------------------------------------------------------------------------------------------
# Aggregation and tables.
# --------------------------------------------------------------------------------------------

def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def fmt(x, nd=2):
    if x is None:
        return "N/A"
    if isinstance(x, int):
        return "{:,}".format(x)
    return "{:,.{}f}".format(x, nd)


def fmt_csv(x, nd=4):
    if x is None:
        return ""
    if isinstance(x, int):
        return str(x)
    return "%.*f" % (nd, x)


def aggregate(results):
    """results[(env, seed, key)] -> per (env, key) averages over seeds."""
    by = {}
    for (env, seed, key), res in results.items():
        by.setdefault((env, key), []).append(res)
    agg = {}
    for (env, key), runs in by.items():
        a = {"seeds": len(runs), "timing": {}, "levels": {}}
        for stage, _ in STAGES:
            vals = [r["metrics"]["timing_ms"].get(stage) for r in runs]
            if all(v is None for v in vals):
                a["timing"][stage] = None
            else:
                a["timing"][stage] = {"mean": mean([v["mean"] for v in vals if v]),
                                      "max_mean": mean([v["max"] for v in vals if v]),
                                      "max": max(v["max"] for v in vals if v)}
        for level, _ in LEVELS:
            evs = [r["eval"].get(level) for r in runs if r["eval"].get(level)]
            if not evs:
                continue
            a["levels"][level] = {c: mean([e[c] for e in evs]) for c in CELLS + METRICS}
        a["arc_voxels"] = mean([r["eval"].get("arc_voxels") for r in runs])
        a["real_voxels"] = mean([r["eval"].get("real_voxels") for r in runs])
        a["points_in"] = mean([r["metrics"].get("points_in") for r in runs])
        a["scans"] = mean([r["metrics"].get("scans") for r in runs])
        agg[(env, key)] = a
    return agg


def write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow(r)


def md_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(["---"] * len(header)) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(lines)


def pair(ours, paper, nd=2):
    return "%s (%s)" % (fmt(ours, nd), fmt(paper, nd))


def col_headers(filters):
    return ["%s r=%g" % (FILTERS[f][0], r) for f in filters for r in RADII_RUN]


def table_iv(out, agg, envs, filters):
    rows_csv = []
    md = ["# Table IV: per-scan timings, ours (paper)", "",
          "Mean ms per scan over all scans, averaged over the seeds; `Max Total Iteration` is the "
          "largest per-scan total of each run, averaged over the seeds (the CSV also has the maximum "
          "over all runs). Paper: i7-11800H, ROS node; ours: see README.md. r_octree = 1 m, K = 2.", ""]
    for env in envs:
        rows = []
        for stage, label in STAGES + [("max_total", MAX_ROW)]:
            row = [label]
            for f in filters:
                for r in RADII_RUN:
                    a = agg.get((env, ("main", f, r)))
                    pi = paper_index(r)
                    p_rows = PAPER_IV.get(env, {}).get(f)
                    if stage == "max_total":
                        t = a["timing"]["total_iteration"] if a else None
                        ours = t["max_mean"] if t else None
                        paper = p_rows[6][pi] if p_rows and pi is not None else None
                        rows_csv.append([env, f, r, "max_total_iteration", fmt_csv(ours),
                                         fmt_csv(t["max"] if t else None), fmt_csv(paper), a["seeds"] if a else 0])
                    else:
                        t = a["timing"][stage] if a else None
                        ours = t["mean"] if t else None
                        si = [s for s, _ in STAGES].index(stage)
                        paper = p_rows[si][pi] if p_rows and pi is not None else None
                        rows_csv.append([env, f, r, stage, fmt_csv(ours), fmt_csv(t["max"] if t else None),
                                         fmt_csv(paper), a["seeds"] if a else 0])
                    row.append(pair(ours, paper))
            rows.append(row)
        md += ["## Env. %d" % env, "", md_table(["Metric"] + col_headers(filters), rows), ""]
    write_csv(os.path.join(out, "table_iv.csv"),
              ["env", "filter", "radius_m", "stage", "ours_mean_ms", "ours_max_ms", "paper_ms", "seeds"], rows_csv)
    with open(os.path.join(out, "table_iv.md"), "w") as f:
        f.write("\n".join(md) + "\n")


def table_v_vi(out, agg, envs, filters, which):
    names = CELLS if which == "v" else METRICS
    paper_tab = PAPER_V if which == "v" else PAPER_VI
    nd = 1 if which == "v" else 2
    title = ("# Table V: confusion matrices, ours (paper)" if which == "v"
             else "# Table VI: metrics in percent, ours (paper)")
    md = [title, "",
          "Positive = arc. TP = arc voxel absent from the result, FN = present, FP = real voxel "
          "absent, TN = present; averaged over the seeds. The paper's numbers are voxel level (its "
          "OctoMap, 1 m). Ours are given twice: presence from the kept points and from the "
          "OctoMap pcd_filter built; point level is in the CSV. Ratios are the mean of the per-run "
          "ratios. r_octree = 1 m, K = 2.", ""]
    rows_csv = []
    for env in envs:
        for level, level_label in LEVELS:
            rows = []
            for n in names:
                row = [n.upper() if which == "v" else n.capitalize() + (" (%)" if which == "vi" else "")]
                for f in filters:
                    for r in RADII_RUN:
                        a = agg.get((env, ("main", f, r)))
                        ours = a["levels"].get(level, {}).get(n) if a else None
                        pi = paper_index(r)
                        pv = paper_tab.get(env, {}).get(f, {}).get(n)
                        paper = pv[pi] if pv and pi is not None and level != "point" else None
                        row.append(pair(ours, paper, nd))
                        rows_csv.append([env, f, r, level, n, fmt_csv(ours), fmt_csv(paper),
                                         a["seeds"] if a else 0])
                rows.append(row)
            if level == "point":
                continue  # CSV only
            a0 = agg.get((env, ("main", filters[0], RADII_RUN[0])))
            extra = ""
            if a0 and a0.get("arc_voxels") is not None:
                extra = " (ours: %.1f arc vs %.0f real voxels per run)" % (a0["arc_voxels"], a0["real_voxels"])
            md += ["## Env. %d, %s%s" % (env, level_label, extra), "",
                   md_table(["Metric"] + col_headers(filters), rows), ""]
    fname = "table_v" if which == "v" else "table_vi"
    write_csv(os.path.join(out, fname + ".csv"),
              ["env", "filter", "radius_m", "level", "metric", "ours", "paper", "seeds"], rows_csv)
    with open(os.path.join(out, fname + ".md"), "w") as f:
        f.write("\n".join(md) + "\n")


def sensitivity(out, agg, envs):
    rows_csv, rows_md = [], []
    for param, value, _, res in SWEEPS:
        for env in envs:
            a = agg.get((env, ("sweep", param, value)))
            if not a:
                continue
            v = a["levels"].get("voxel", {})
            vm = a["levels"].get("voxel_map", {})
            t = a["timing"].get("total_iteration") or {}
            paper = PAPER_SWEEP_F1.get((param, value))
            rows_csv.append([param, value, env, a["seeds"], "%g" % res,
                             fmt_csv(v.get("precision")), fmt_csv(v.get("recall")), fmt_csv(v.get("f1")),
                             fmt_csv(vm.get("precision")), fmt_csv(vm.get("recall")), fmt_csv(vm.get("f1")),
                             fmt_csv(v.get("tp")), fmt_csv(v.get("fn")), fmt_csv(v.get("fp")),
                             fmt_csv(t.get("mean")), fmt_csv(t.get("max")), fmt_csv(paper)])
            rows_md.append([param, value, env, fmt(v.get("precision")), fmt(v.get("recall")), fmt(v.get("f1")),
                            fmt(vm.get("f1")), "%s / %s / %s" % (fmt(v.get("tp"), 1), fmt(v.get("fn"), 1), fmt(v.get("fp"), 1)),
                            fmt(t.get("mean")), fmt(t.get("max")), fmt(paper, 1)])
    write_csv(os.path.join(out, "sensitivity.csv"),
              ["parameter", "value", "env", "seeds", "eval_resolution_m", "voxel_precision", "voxel_recall",
               "voxel_f1", "map_precision", "map_recall", "map_f1", "voxel_tp", "voxel_fn", "voxel_fp",
               "total_iteration_mean_ms", "total_iteration_max_ms", "paper_f1_avg_envs"], rows_csv)
    md = ["# Sensitivity sweeps (Sec. V-B), TPRF", "",
          "One parameter varied at a time around r = 1.5 m, K = 2, beta = 0.15 r, p_floor = 0.02, "
          "tau_buffer = 0.2 s (2 scans at 10 Hz), r_octree = 1 m. tau_buffer is pcd_filter "
          "--buffer-scans (10 Hz). The r_octree rows are scored at that voxel size. Voxel metrics in "
          "percent, averaged over the seeds. " + PAPER_SWEEP_NOTE, "",
          md_table(["Parameter", "Value", "Env", "P (voxel)", "R (voxel)", "F1 (voxel)", "F1 (map)",
                    "TP / FN / FP", "Total iter. mean ms", "max ms", "Paper F1 (avg envs)"], rows_md), ""]
    with open(os.path.join(out, "sensitivity.md"), "w") as f:
        f.write("\n".join(md) + "\n")


def sh(cmd):
    try:
        return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                              universal_newlines=True).stdout.strip()
    except OSError:
        return ""


def machine():
    model = ""
    for line in sh(["lscpu"]).splitlines():
        if line.startswith("Model name"):
            model = line.split(":", 1)[1].strip()
    ram = ""
    try:
        with open("/proc/meminfo") as f:
            kb = int(f.readline().split()[1])
            ram = "%.1f GiB" % (kb / 1024.0 / 1024.0)
    except (OSError, ValueError, IndexError):
        pass
    return {"nproc": sh(["nproc"]), "cpu": model or platform.processor(), "ram": ram,
            "os": platform.platform()}


def write_readme(out, args, cmdline, wall, scans_used, envs, seeds, sweep_envs, sweep_seeds, filters):
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    commit = sh(["git", "-C", root, "rev-parse", "HEAD"])
    dirty = [l[3:] for l in sh(["git", "-C", root, "status", "--porcelain", "--untracked-files=no"]).splitlines()
             if l[3:].startswith(("src/", "include/", "apps/"))]
    m = machine()
    binary = find_tool(args.build, "pcd_filter")
    bin_time = datetime.datetime.utcfromtimestamp(os.path.getmtime(binary)).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        "# Reproduction of the paper's Tables IV-VI on simulated data", "",
        "Produced by `scripts/reproduce_paper.py` (one command; the tables are regenerated from scratch).", "",
        "## Exact command", "", "```sh", cmdline, "```", "",
        "- date: %s" % datetime.datetime.now().strftime("%Y-%m-%d %H:%M %Z").strip(),
        "- wall time: %.1f min" % (wall / 60.0),
        "- machine: %s, nproc %s, RAM %s, %s" % (m["cpu"], m["nproc"], m["ram"], m["os"]),
        "- git commit: %s%s" % (commit, (" with uncommitted changes in: " + ", ".join(dirty)) if dirty else ""),
        "- pcd_filter binary built: %s" % bin_time,
        "- environments: %s; seeds: %s (%d per environment)" % (" ".join(map(str, envs)), " ".join(map(str, seeds)), len(seeds)),
        "- scans per flight: %s" % ", ".join("Env. %d: %d" % (e, scans_used[e]) for e in envs if e in scans_used),
        "- filters: %s at r = %s m; r_octree = %g m, K = %d, TPRF buffer 2 scans (tau = 0.2 s at 10 Hz, "
        "sliding, pcd_filter default schedule), intensity threshold 10" % (
            ", ".join(FILTERS[f][0] for f in filters), ", ".join("%g" % r for r in RADII_RUN), OCTREE_RESOLUTION, K),
        "- sensitivity sweeps: %s" % ("environments %s, seeds %s" % (" ".join(map(str, sweep_envs)), " ".join(map(str, sweep_seeds)))
                                     if sweep_envs else "not run"),
        "", "The paper's full configuration (the script's defaults) is 3 environments x 10 seeds at the "
        "Table III scan counts (1160, 1060, 1180): `python3 scripts/reproduce_paper.py --out docs/results`.",
        "", "## Files", "",
        "- `table_iv.md` / `.csv`: per-stage timings, mean and max ms per scan, next to Table IV.",
        "- `table_v.md` / `.csv`: confusion matrices next to Table V (voxels from the kept points, from the map; points in the CSV).",
        "- `table_vi.md` / `.csv`: accuracy, precision, recall, F1 next to Table VI.",
        "- `sensitivity.md` / `.csv`: TPRF sweeps over K, beta, p_floor, tau_buffer, r_octree (Sec. V-B).",
        "", "In the Markdown tables each cell is `ours (paper)`.", "",
    ]
    extra = os.path.join(out, "NOTES.md")
    if os.path.exists(extra):
        lines += ["See NOTES.md for the reading of the results.", ""]
    with open(os.path.join(out, "README.md"), "w") as f:
        f.write("\n".join(lines))


# --------------------------------------------------------------------------------------------

RADII_RUN = list(RADII)
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    global RADII_RUN
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="output directory of the tables (e.g. docs/results)")
    ap.add_argument("--build", default=os.path.join(REPO, "build"),
                    help="CMake build directory with apps/pcd_* (default: the checkout's build/)")
    ap.add_argument("--envs", type=int, nargs="+", default=[1, 2, 3], choices=[1, 2, 3])
    ap.add_argument("--seeds", type=int, default=10, help="seeds 1..N per environment (default 10)")
    ap.add_argument("--scans", type=int, default=0, help="scans per flight (default: Table III counts)")
    ap.add_argument("--filters", nargs="+", default=DEFAULT_FILTERS, choices=sorted(FILTERS),
                    help="filters of Tables IV-VI (default: %s)" % " ".join(DEFAULT_FILTERS))
    ap.add_argument("--radii", type=float, nargs="+", default=RADII, help="search radii, m (default 0.5 1.5 2.5)")
    ap.add_argument("--sweep-envs", type=int, nargs="*", default=None,
                    help="environments of the sensitivity sweeps (default: all --envs; none: skip)")
    ap.add_argument("--sweep-seeds", type=int, default=None, help="seeds 1..N of the sweeps (default: --seeds)")
    ap.add_argument("--no-sweeps", action="store_true", help="skip the sensitivity sweeps")
    ap.add_argument("--sweep-params", nargs="+", default=None, choices=sorted(set(p for p, _, _, _ in SWEEPS)),
                    help="only these swept parameters (default: all)")
    ap.add_argument("--jobs", type=int, default=1, help="filter runs in parallel (default 1: clean timings)")
    ap.add_argument("--sim-threads", type=int, default=1, help="pcd_simulate --threads (default 1)")
    ap.add_argument("--quick", action="store_true",
                    help="smoke run: Env. 1, 1 seed, 100 scans, r = 1.5 only, no sweeps")
    ap.add_argument("--work", default=None, help="work directory (default: a temporary one, deleted)")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every command")
    args = ap.parse_args()

    if args.quick:
        args.envs, args.seeds, args.scans, args.radii, args.no_sweeps = [1], 1, args.scans or 100, [1.5], True
    RADII_RUN = list(args.radii)
    seeds = list(range(1, args.seeds + 1))
    sweep_envs = [] if args.no_sweeps else (args.envs if args.sweep_envs is None else args.sweep_envs)
    sweep_seeds = list(range(1, (args.sweep_seeds if args.sweep_seeds is not None else args.seeds) + 1))
    cmdline = "python3 " + " ".join([os.path.relpath(sys.argv[0]) if os.path.exists(sys.argv[0]) else sys.argv[0]] + sys.argv[1:])

    runner = Runner(args)
    os.makedirs(args.out, exist_ok=True)
    work_root = args.work or tempfile.mkdtemp(prefix="arcfilter_repro_")
    os.makedirs(work_root, exist_ok=True)
    t_start = time.time()
    results = {}
    scans_used = {}
    flights = sorted(set((e, s) for e in args.envs for s in seeds) |
                     set((e, s) for e in sweep_envs for s in sweep_seeds))
    try:
        for n, (env, seed) in enumerate(flights, 1):
            raw = os.path.join(work_root, "env%d_seed%d" % (env, seed))
            t0 = time.time()
            manifest = runner.simulate(env, seed, args.scans, raw)
            scans_used[env] = manifest["flight"]["scans"]
            configs = []
            if env in args.envs and seed in seeds:
                configs += main_configs(args.filters)
            if env in sweep_envs and seed in sweep_seeds:
                configs += sweep_configs(args.sweep_params)
            # Identical configurations (e.g. the sweep's default = TPRF at r = 1.5) run once.
            unique = {}
            for key, _, _, fargs, res in configs:
                unique.setdefault(canonical(fargs, res), (key, fargs, res, []))[3].append(key)

            def job(item):
                i, (key, fargs, res, keys) = item
                return keys, runner.filter_and_score(raw, work_root, "run%03d" % i, fargs, res)

            with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
                for keys, res in pool.map(job, list(enumerate(unique.values()))):
                    for k in keys:
                        results[(env, seed, k)] = res
            shutil.rmtree(raw, ignore_errors=True)
            print("[%d/%d] env %d seed %d: %d scans, %d runs, %.0f s (total %.1f min)" % (
                n, len(flights), env, seed, scans_used[env], len(unique), time.time() - t0,
                (time.time() - t_start) / 60.0), flush=True)
    finally:
        if not args.work:
            shutil.rmtree(work_root, ignore_errors=True)

    agg = aggregate(results)
    table_iv(args.out, agg, args.envs, args.filters)
    table_v_vi(args.out, agg, args.envs, args.filters, "v")
    table_v_vi(args.out, agg, args.envs, args.filters, "vi")
    sensitivity(args.out, agg, sweep_envs)
    with open(os.path.join(args.out, "runs.json"), "w") as f:
        json.dump([{"env": e, "seed": s, "config": list(k), "eval": r["eval"],
                    "timing_ms": r["metrics"]["timing_ms"], "points_in": r["metrics"].get("points_in"),
                    "points_kept": r["metrics"].get("points_kept"), "scans": r["metrics"].get("scans")}
                   for (e, s, k), r in sorted(results.items(), key=lambda x: (x[0][0], x[0][1], str(x[0][2])))],
                  f, indent=1)
    wall = time.time() - t_start
    write_readme(args.out, args, cmdline, wall, scans_used, args.envs, seeds, sweep_envs, sweep_seeds, args.filters)
    print("wrote %s (%.1f min)" % (args.out, wall / 60.0))
    # Headline: Table VI F1 at r = 1.5 (voxel from points).
    for env in args.envs:
        parts = []
        for f in args.filters:
            a = agg.get((env, ("main", f, 1.5)))
            if a and "voxel" in a["levels"]:
                pv = PAPER_VI.get(env, {}).get(f, {}).get("f1")
                parts.append("%s F1 %s (paper %s)" % (FILTERS[f][0], fmt(a["levels"]["voxel"]["f1"]), fmt(pv[1] if pv else None)))
        if parts:
            print("Env. %d r=1.5: %s" % (env, "; ".join(parts)))
    if os.path.abspath(args.out) == os.path.join(ROOT, "docs", "results"):
        rows = []
        f1 = lambda env: agg.get((env, ("main", "tprf", 1.5)), {}).get("levels", {}).get("voxel", {}).get("f1")
        paper = lambda env: PAPER_VI.get(env, {}).get("tprf", {}).get("f1", [None, None])[1]
        if all(f1(e) is not None for e in args.envs):
            rows.append(("voxel F1 of the paper's TPRF at r = 1.5 m, env %s (the paper's)" % " / ".join(map(str, args.envs)),
                         " / ".join("%.1f %%" % f1(e) for e in args.envs) + " (" +
                         " / ".join("%.1f" % paper(e) if paper(e) is not None else "-" for e in args.envs) + ")",
                         "full Table III flights, %d seeds each, simulated" % len(seeds),
                         "`python3 scripts/reproduce_paper.py --out docs/results --seeds %d --sweep-envs 1 --sweep-seeds 1`"
                         % len(seeds)))
        write_summary("reproduce_paper.py", rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
