#!/usr/bin/env python3
"""Score the filters on the real LiDAR frames in ../shared/data.

    python3 scripts/real_data.py --out docs/results

- WADS (wads36: 10 frames, 32-beam Velodyne in falling snow, label 1 = falling snow): point-level
  precision, recall and F1 of ROR, LIOR and the TPRF with a one-scan buffer (the frames are not
  co-registered: identity VIEWPOINT, moving vehicle), at the project's default parameters and on a
  small grid of radii/K suited to a 32-beam street-scale sensor, next to published WADS figures.
- KITTI (kitti00: 20 frames, HDL-64E, ground-truth poses, every point real): transient particles
  from the simulator's arc model are injected with pcd_inject_arcs, then the share of real points
  and real voxels kept and the share of particles removed are reported for TPRF and ROR (LIOR
  needs intensity, which these KITTI frames do not carry).

Writes real_data.md and real_data.csv. When ../shared/data is absent it says so and exits 0.
Python 3 standard library only. Filters are data (WADS_CONFIGS, KITTI_CONFIGS): one line each.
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
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# (label, pcd_filter arguments). "default" = the project's / paper's defaults (r = 1.5 m, K = 2).
WADS_CONFIGS = [
    ("ROR r=1.5 K=2 (default)", "ror", ["--filter", "ror", "--radius", "1.5", "--k", "2"]),
    ("LIOR r=1.5 K=2 I<10 (default)", "lior", ["--filter", "lior", "--radius", "1.5", "--k", "2", "--intensity-threshold", "10"]),
    ("TPRF r=1.5 K=2 M=1 (default, 1 scan)", "tprf", ["--filter", "tprf", "--radius", "1.5", "--k", "2", "--buffer-scans", "1"]),
    # The range-adaptive baselines with their published parameters (include/arcfilter/filters/dror.h, dsor.h).
    ("DROR (published parameters)", "dror", ["--filter", "dror"]),
    ("DSOR (published parameters)", "dsor", ["--filter", "dsor"]),
]
N_DEFAULT_WADS = len(WADS_CONFIGS)
# A small grid for the WADS sensor (snow flakes are isolated returns within a few metres of the
# sensor; real structure is dense near it): radii 0.2-0.5 m, K = 2-3, and LIOR's range-dependent
# threshold. Chosen from the sensor geometry, not fitted; all rows are reported.
for r in (0.2, 0.3, 0.5):
    for k in (2, 3):
        WADS_CONFIGS.append(("ROR r=%g K=%d" % (r, k), "ror", ["--filter", "ror", "--radius", "%g" % r, "--k", str(k)]))
        WADS_CONFIGS.append(("LIOR r=%g K=%d I<10" % (r, k), "lior",
                             ["--filter", "lior", "--radius", "%g" % r, "--k", str(k), "--intensity-threshold", "10"]))
        WADS_CONFIGS.append(("TPRF r=%g K=%d M=1" % (r, k), "tprf",
                             ["--filter", "tprf", "--radius", "%g" % r, "--k", str(k), "--buffer-scans", "1"]))
WADS_CONFIGS.append(("LIOR r=0.3 K=3 range threshold", "lior",
                     ["--filter", "lior", "--radius", "0.3", "--k", "3", "--lior-range-threshold"]))

KITTI_CONFIGS = [
    ("TPRF r=1.5 K=2 M=2 (default)", "tprf", ["--filter", "tprf", "--radius", "1.5", "--k", "2", "--buffer-scans", "2"]),
    ("TPRF r=0.5 K=2 M=2", "tprf", ["--filter", "tprf", "--radius", "0.5", "--k", "2", "--buffer-scans", "2"]),
    ("ROR r=1.5 K=2 (default)", "ror", ["--filter", "ror", "--radius", "1.5", "--k", "2"]),
    ("ROR r=0.5 K=2", "ror", ["--filter", "ror", "--radius", "0.5", "--k", "2"]),
]

# Published WADS point-level figures for classical filters. Only figures checked against the
# source may go in "value"; the sources are listed either way (see real_data.md).
PUBLISHED_WADS = [
    # filter, precision %, recall %, F1 % (computed from P and R where the source gives no F1), source
    ("DROR", 71.51, 91.89, None,
     "LAPRNet (Lightweight Airborne Particle Removal Network, Springer, doi:10.1007/978-981-97-0376-0_22), "
     "table \"Comparison on the WADS Dataset\" as given in the README of github.com/Qizhi697/lidar_denoise; "
     "the row cites Charron et al., CRV 2018. These appear to be the DSOR paper's figures (Kurup and Bos, "
     "arXiv:2109.07078); not checked against that paper here"),
    ("DSOR", 65.07, 95.60, None, "same table and source as the DROR row (the row cites Kurup and Bos 2021)"),
    ("LIOR", 82.7, 90.8, None,
     "secondary survey note (\"Precision ~82.7 %, Recall ~90.8 %\") with no primary source or protocol given: "
     "unverified (F1 86.6)"),
]
PUBLISHED_WADS_MISSING = ("ROR and SOR: no published point-level WADS figure was found in the material reachable "
                          "from this machine (Park et al.'s LIOR paper evaluates on its own data; the DDIOR paper, "
                          "Remote Sensing 14(6):1468, compares ROR/SOR/DROR/DSOR/LIOR on WADS but its table could "
                          "not be read here).")


def run(cmd, verbose=False):
    t0 = time.time()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True)
    if verbose:
        print("  %.1fs  %s" % (time.time() - t0, " ".join(cmd)), flush=True)
    if p.returncode != 0:
        raise RuntimeError("command failed (%d): %s\n%s" % (p.returncode, " ".join(cmd), p.stderr.strip()))
    if "warning" in p.stderr:
        print("%s: %s" % (os.path.basename(cmd[0]), p.stderr.strip()), file=sys.stderr)
    return p.stdout


def tool(build, name):
    for c in (os.path.join(build, "apps", name), os.path.join(build, name)):
        if os.path.isfile(c) and os.access(c, os.X_OK):
            return c
    w = shutil.which(name)
    if w:
        return w
    sys.exit("real_data.py: %s not found under %s/apps (build it: cmake --build %s --target %s)" % (name, build, build, name))


def write_pose_file(seq_dir, path):
    """TUM pose file from the VIEWPOINT lines of a PCD sequence, at full text precision.

    pcd_filter writes its output VIEWPOINT with 6 significant digits, so scoring a sequence whose
    poses have more digits (KITTI) against the filtered copy would transform the two differently;
    giving both tools the same pose file avoids it."""
    names = sorted((n for n in os.listdir(seq_dir) if n.endswith(".pcd")), key=natural_key)
    with open(path, "w") as out:
        for i, n in enumerate(names):
            vp = None
            with open(os.path.join(seq_dir, n), "rb") as f:
                for line in f:
                    if line.startswith(b"VIEWPOINT"):
                        vp = line.decode().split()[1:8]
                        break
                    if line.startswith(b"DATA"):
                        break
            tx, ty, tz, qw, qx, qy, qz = vp if vp else ["0", "0", "0", "1", "0", "0", "0"]
            out.write("%.1f %s %s %s %s %s %s %s\n" % (i * 0.1, tx, ty, tz, qx, qy, qz, qw))
    return path


def natural_key(name):
    import re
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def filter_and_score(tools, raw, work, tag, fargs, verbose, resolution=1.0, poses=None):
    out = os.path.join(work, tag)
    metrics = os.path.join(work, tag + ".json")
    bt = os.path.join(work, tag + ".bt")
    pose_args = ["--poses", poses] if poses else []
    run([tools["pcd_filter"], raw, "-q", "--output-dir", out, "--metrics", metrics, "--map", bt] + fargs + pose_args, verbose)
    ev = json.loads(run([tools["pcd_evaluate"], "--raw", raw, "--filtered", out, "--resolution", "%g" % resolution,
                         "--map", bt, "--json"] + pose_args, verbose))
    with open(metrics) as f:
        m = json.load(f)
    shutil.rmtree(out, ignore_errors=True)
    for p in (metrics, bt):
        if os.path.exists(p):
            os.remove(p)
    return ev, m


def sh(cmd):
    try:
        return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, universal_newlines=True).stdout.strip()
    except OSError:
        return ""


def machine_line():
    model = ""
    for line in sh(["lscpu"]).splitlines():
        if line.startswith("Model name"):
            model = line.split(":", 1)[1].strip()
    try:
        with open("/proc/meminfo") as f:
            ram = "%.1f GiB" % (int(f.readline().split()[1]) / 1048576.0)
    except (OSError, ValueError, IndexError):
        ram = "?"
    return "%s, nproc %s, RAM %s, %s" % (model, sh(["nproc"]), ram, platform.platform())


def pct(a, b):
    return 100.0 * a / b if b else None


def f2(x):
    return "N/A" if x is None else "%.2f" % x


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="output directory (e.g. docs/results)")
    ap.add_argument("--build", default=os.path.join(REPO, "build"), help="build directory (default: the checkout's build/)")
    ap.add_argument("--shared", default=os.path.join(os.path.dirname(REPO), "shared", "data"),
                    help="shared data directory (default: ../shared/data beside the checkout)")
    ap.add_argument("--kitti-seeds", type=int, default=3, help="injection seeds 1..N on KITTI (default 3)")
    ap.add_argument("--rate", type=float, default=50.0, help="pcd_inject_arcs --rate, particles/s (default 50)")
    ap.add_argument("--skip-wads", action="store_true")
    ap.add_argument("--skip-kitti", action="store_true")
    ap.add_argument("--wads-default-only", action="store_true", help="only the default-parameter WADS rows")
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args()

    wads = os.path.join(args.shared, "wads36")
    kitti = os.path.join(args.shared, "kitti00")
    if not os.path.isdir(wads) and not os.path.isdir(kitti):
        print("real_data.py: %s not found (no wads36/ or kitti00/): nothing to do" % args.shared)
        return 0
    tools = {n: tool(args.build, n) for n in ("pcd_filter", "pcd_evaluate", "pcd_inject_arcs")}
    os.makedirs(args.out, exist_ok=True)
    work = tempfile.mkdtemp(prefix="arcfilter_real_")
    t_start = time.time()
    rows_csv = []
    md_wads, md_kitti = [], []
    try:
        if os.path.isdir(wads) and not args.skip_wads:
            configs = WADS_CONFIGS[:N_DEFAULT_WADS] if args.wads_default_only else WADS_CONFIGS
            table = []
            for i, (label, fname, fargs) in enumerate(configs):
                t0 = time.time()
                ev, m = filter_and_score(tools, wads, work, "wads%02d" % i, fargs, args.verbose)
                p = ev["point"]
                table.append((label, p, m))
                rows_csv.append(["wads36", label, fname, " ".join(fargs), p["tp"], p["fn"], p["fp"], p["tn"],
                                 "%.4f" % p["precision"], "%.4f" % p["recall"], "%.4f" % p["f1"], "", "", "",
                                 "%.3f" % m["timing_ms"]["total_iteration"]["mean"]])
                if args.verbose:
                    print("WADS %s: P %.2f R %.2f F1 %.2f (%.0f s)" % (label, p["precision"], p["recall"], p["f1"], time.time() - t0))
            best = {}
            for label, p, _ in table:
                fam = label.split()[0]
                if fam not in best or p["f1"] > best[fam][1]["f1"]:
                    best[fam] = (label, p)
            md_wads += ["## WADS sequence 36 (falling snow), point level", "",
                        "10 frames, %s points, of which %s labelled falling snow (WADS class 110). Positive = snow; "
                        "TP = snow point removed, FP = other point removed. Single scan for every filter (TPRF with "
                        "`--buffer-scans 1`). Rows marked * have the best F1 of their filter on this grid (the grid is "
                        "evaluated on the same frames, so those rows are optimistic)." % (
                            "{:,}".format(table[0][1]["tp"] + table[0][1]["fn"] + table[0][1]["fp"] + table[0][1]["tn"]),
                            "{:,}".format(table[0][1]["tp"] + table[0][1]["fn"])), "",
                        "| Filter | P (%) | R (%) | F1 (%) | TP | FN | FP | TN | mean ms/scan |", "|---|---|---|---|---|---|---|---|---|"]
            for label, p, m in table:
                star = " *" if best.get(label.split()[0], (None,))[0] == label else ""
                md_wads.append("| %s%s | %.2f | %.2f | %.2f | %s | %s | %s | %s | %.1f |" % (
                    label, star, p["precision"], p["recall"], p["f1"], "{:,}".format(p["tp"]), "{:,}".format(p["fn"]),
                    "{:,}".format(p["fp"]), "{:,}".format(p["tn"]), m["timing_ms"]["total_iteration"]["mean"]))
            md_wads.append("")

        if os.path.isdir(kitti) and not args.skip_kitti:
            agg = {}
            injected_total = 0
            for seed in range(1, args.kitti_seeds + 1):
                inj = os.path.join(work, "kitti_inj_%d" % seed)
                out = run([tools["pcd_inject_arcs"], "--input", kitti, "--output-dir", inj, "--seed", str(seed),
                           "--rate", "%g" % args.rate], args.verbose)
                if args.verbose:
                    print(out.strip())
                poses = write_pose_file(inj, os.path.join(work, "kitti_poses_%d.txt" % seed))
                for i, (label, fname, fargs) in enumerate(KITTI_CONFIGS):
                    ev, m = filter_and_score(tools, inj, work, "kitti%d_%02d" % (seed, i), fargs, args.verbose,
                                             poses=poses)
                    a = agg.setdefault(label, {"fname": fname, "fargs": fargs, "p": [0, 0, 0, 0], "v": [0, 0, 0, 0],
                                               "vm": [0, 0, 0, 0], "ms": []})
                    for key, lvl in (("p", "point"), ("v", "voxel"), ("vm", "voxel_map")):
                        for j, c in enumerate(("tp", "fn", "fp", "tn")):
                            a[key][j] += ev[lvl][c]
                    a["ms"].append(m["timing_ms"]["total_iteration"]["mean"])
                shutil.rmtree(inj, ignore_errors=True)
            md_kitti += ["## KITTI 00 (frames 0-19) with injected transient particles", "",
                         "`pcd_inject_arcs --rate %g --seed S` for S = 1..%d (the simulator's ArcModel: Table I spreads "
                         "around a contact point 10 m above the middle of the car's path, lifetime 1-4 scans, bursts in "
                         "0.5 s windows; particles kept only 2-60 m from the sensor and 0.5 m above the local ground). "
                         "Counts summed over the seeds. Real share kept = TN / (TN + FP); particles removed = TP / (TP + FN). "
                         "Voxels: 1 m, presence from the kept points (map: from the OctoMap). LIOR is not run: these KITTI "
                         "frames have no intensity field." % (args.rate, args.kitti_seeds), "",
                         "| Filter | real points kept (%) | particles removed (%) | real voxels kept (%) | particle voxels removed (%) | real voxels kept, map (%) | particle points | mean ms/scan |",
                         "|---|---|---|---|---|---|---|---|"]
            for label, fname, fargs in KITTI_CONFIGS:
                a = agg[label]
                tp, fn, fp, tn = a["p"]
                vtp, vfn, vfp, vtn = a["v"]
                mtp, mfn, mfp, mtn = a["vm"]
                injected_total = tp + fn
                real_kept, part_removed = pct(tn, tn + fp), pct(tp, tp + fn)
                vreal, vpart, mreal = pct(vtn, vtn + vfp), pct(vtp, vtp + vfn), pct(mtn, mtn + mfp)
                ms = sum(a["ms"]) / len(a["ms"])
                md_kitti.append("| %s | %s | %s | %s | %s | %s | %d | %.1f |" % (
                    label, "%.3f" % real_kept if real_kept is not None else "N/A", f2(part_removed), f2(vreal), f2(vpart),
                    f2(mreal), tp + fn, ms))
                rows_csv.append(["kitti00+inject", label, fname, " ".join(fargs), tp, fn, fp, tn, "", "", "",
                                 "%.4f" % real_kept if real_kept is not None else "",
                                 "%.4f" % part_removed if part_removed is not None else "",
                                 "%.4f" % vreal if vreal is not None else "", "%.3f" % ms])
            md_kitti.append("")
    finally:
        shutil.rmtree(work, ignore_errors=True)

    wall = time.time() - t_start
    with open(os.path.join(args.out, "real_data.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["data", "config", "filter", "pcd_filter_args", "tp", "fn", "fp", "tn", "precision", "recall", "f1",
                    "real_points_kept_pct", "particles_removed_pct", "real_voxels_kept_pct", "total_iteration_mean_ms"])
        w.writerows(rows_csv)
    cmdline = "python3 " + " ".join([os.path.relpath(sys.argv[0])] + sys.argv[1:])
    lines = ["# Real data: WADS (snow) and KITTI with injected particles", "",
             "## Command", "", "```sh", cmdline, "```", "",
             "- date: %s; wall time %.1f min" % (datetime.datetime.now().strftime("%Y-%m-%d %H:%M"), wall / 60.0),
             "- machine: %s" % machine_line(),
             "- git commit: %s" % sh(["git", "-C", REPO, "rev-parse", "HEAD"]),
             "- tools: %s" % ", ".join(tools.values()), ""]
    lines += md_wads
    if md_wads:
        lines += ["### Published WADS figures for the classical filters", "",
                  "Point level, positive = falling snow; F1 = 2PR / (P + R) computed here from the published P and R.", "",
                  "| Filter | P (%) | R (%) | F1 (%) | source |", "|---|---|---|---|---|"]
        for name, p_, r_, f_, src in PUBLISHED_WADS:
            f1 = f_ if f_ is not None else 2 * p_ * r_ / (p_ + r_)
            lines.append("| %s | %.2f | %.2f | %.1f | %s |" % (name, p_, r_, f1, src))
        lines += ["", PUBLISHED_WADS_MISSING, "",
                  "Published figures are over whole WADS sequences with each paper's own parameters and "
                  "protocol (e.g. whether accumulated snow counts as snow); ours are 10 frames of sequence 36, "
                  "so they compare in kind, not to the decimal.", ""]
    lines += md_kitti
    with open(os.path.join(args.out, "real_data.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("wrote %s/real_data.md and real_data.csv (%.1f min)" % (args.out, wall / 60.0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
