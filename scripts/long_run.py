#!/usr/bin/env python3
"""Long-run check of pcd_filter (memory and time stay flat).

Memory is followed in one run through pcd_filter --timing-csv (resident set size after every
scan), so the file-name list, built before the first scan, is the same at both points.

Simulates a 1,000-scan Env 1 flight once, then feeds pcd_filter a 10,000-scan sequence that loops
over it ten times (a list file naming the same scans again and again: the flight loops over the
same area). Runs the first 1,000 scans and the whole 10,000 separately and compares:
  - peak RSS after 1,000 and after 10,000 scans, against the growth of the map's own memory
    (OcTree::memoryUsage) over the same span;
  - the per-scan Total Iteration time around scan 1,000 and around scan 10,000 (median of the
    last 100 scans of each run).
Writes a Markdown report (default docs/results/long_run.md) and its rows of docs/results/summary.md.

Then, when bench/long_run_pairs is built, the same comparison without the machine's drift: the
pipeline's state after 10,000 scans against its state after 1,000, timed on the same scans in
alternating turns.

usage: python3 scripts/long_run.py [--build build] [--work DIR] [--out docs/results/long_run.md] [--loops 10]
                           [--pairs-tool build-bench/bench/long_run_pairs]
"""
import argparse, csv, datetime, json, os, shutil, statistics, subprocess, sys, tempfile, time

from script_common import ROOT, built_tools, git_commit, machine, write_summary

def run(cmd):
    t0 = time.time()
    subprocess.run(cmd, check=True)
    return time.time() - t0

def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--work", default=None)
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "results", "long_run.md"))
    ap.add_argument("--scans", type=int, default=1000)
    ap.add_argument("--loops", type=int, default=10)
    ap.add_argument("--pairs-tool", default=os.path.join(ROOT, "build-bench", "bench", "long_run_pairs"),
                    help="bench/long_run_pairs.cpp, built with -DARCFILTER_BUILD_BENCHMARKS=ON (skipped when absent)")
    ap.add_argument("--pair-runs", type=int, default=3)
    a = ap.parse_args()
    sim, flt = built_tools(a.build, ("pcd_simulate", "pcd_filter"), "long_run.py")
    work = a.work or tempfile.mkdtemp(prefix="arcfilter_longrun_")
    os.makedirs(work, exist_ok=True)
    raw = os.path.join(work, "raw")
    t_sim = run([sim, "--env", "1", "--seed", "3", "--scans", str(a.scans), "-o", raw, "-q"])
    names = sorted(f for f in os.listdir(raw) if f.endswith(".pcd"))
    results = {}
    for total in (a.scans, a.scans * a.loops):
        lst = os.path.join(work, f"list_{total}.txt")
        with open(lst, "w") as f:
            for i in range(total):
                f.write(os.path.join(raw, names[i % len(names)]) + "\n")
        m = os.path.join(work, f"m_{total}.json")
        t = os.path.join(work, f"t_{total}.csv")
        wall = run([flt, "@" + lst, "-q", "--metrics", m, "--timing-csv", t, "--map", os.path.join(work, f"map_{total}.bt")])
        metrics = json.load(open(m))
        rows = list(csv.DictReader(open(t)))
        tail = [float(r["total_iteration_ms"]) for r in rows[-100:]]
        results[total] = dict(wall=wall, rss=metrics["peak_rss_kb"], map=metrics["map_memory_bytes"], rows=rows,
                              voxels=metrics["occupied_voxels"], tail_median=statistics.median(tail),
                              mean=metrics["timing_ms"]["total_iteration"]["mean"])
    # The same short run again, in a fresh process right after the long one: if it is as slow as
    # the end of the long run, the slowdown is the machine's state, not pcd_filter's.
    t_after = os.path.join(work, "t_after.csv")
    run([flt, "@" + os.path.join(work, f"list_{a.scans}.txt"), "-q", "--timing-csv", t_after])
    after_rows = list(csv.DictReader(open(t_after)))
    t_fresh_after = statistics.median(float(r["total_iteration_ms"]) for r in after_rows[-100:])
    r1, r2 = results[a.scans], results[a.scans * a.loops]
    long_rows = r2["rows"]
    rss_at_1k = int(long_rows[a.scans - 1]["rss_kb"])
    rss_at_end = int(long_rows[-1]["rss_kb"])
    rss_growth = (rss_at_end - rss_at_1k) * 1024
    # Per-scan time within the same long run: the 100 scans up to scan 1,000 vs the last 100.
    t_at_1k = statistics.median(float(r["total_iteration_ms"]) for r in long_rows[a.scans - 100:a.scans])
    t_at_end = statistics.median(float(r["total_iteration_ms"]) for r in long_rows[-100:])
    map_growth = r2["map"] - r1["map"]
    time_ratio = t_at_end / t_at_1k
    commit = git_commit()
    explained = abs(rss_growth - map_growth) <= 0.10 * max(rss_at_1k * 1024, 1)
    lines = [
        "# Long runs: memory and time stay flat",
        "",
        f"Command: `python3 scripts/long_run.py --scans {a.scans} --loops {a.loops}` "
        f"(commit {commit}, {datetime.date.today()}). Machine: {machine()}.",
        f"Input: `pcd_simulate --env 1 --seed 3 --scans {a.scans}` ({t_sim:.0f} s), looped {a.loops} times through a list "
        f"file into a {a.scans * a.loops}-scan sequence; `pcd_filter` defaults (ratf, map at 1 m).",
        "",
        "| | after %d scans | after %d scans | growth |" % (a.scans, a.scans * a.loops),
        "| --- | --- | --- | --- |",
        f"| resident memory in the {a.scans * a.loops}-scan run | {rss_at_1k / 1024:.1f} MiB | {rss_at_end / 1024:.1f} MiB | {rss_growth / 2**20:+.2f} MiB |",
        f"| peak RSS of a run of that length | {r1['rss'] / 1024:.1f} MiB | {r2['rss'] / 1024:.1f} MiB | {(r2['rss'] - r1['rss']) / 1024:+.2f} MiB (includes the list of {a.scans * a.loops} file names) |",
        f"| map memory (OcTree::memoryUsage) | {r1['map'] / 2**20:.2f} MiB | {r2['map'] / 2**20:.2f} MiB | {map_growth / 2**20:+.2f} MiB |",
        f"| occupied voxels | {r1['voxels']} | {r2['voxels']} | {r2['voxels'] - r1['voxels']:+d} |",
        f"| Total Iteration in the {a.scans * a.loops}-scan run, median of the 100 scans before | {t_at_1k:.3f} ms | {t_at_end:.3f} ms | x{time_ratio:.3f} |",
        f"| Total Iteration, mean over the run | {r1['mean']:.3f} ms | {r2['mean']:.3f} ms | |",
        f"| wall time (I/O included) | {r1['wall']:.1f} s | {r2['wall']:.1f} s | |",
        "",
        f"RSS growth minus map growth: {(rss_growth - map_growth) / 2**20:+.2f} MiB, "
        f"{'within' if explained else 'NOT within'} 10 % of the resident memory at scan {a.scans}. "
        f"Per-scan time at the end vs. at scan {a.scans}: x{time_ratio:.3f} "
        f"({'within' if abs(time_ratio - 1) <= 0.10 else 'NOT within'} 10 %).",
        "",
        f"The {a.scans}-scan run repeated in a fresh process right after the long run: median of its last 100 "
        f"scans {t_fresh_after:.3f} ms (x{t_fresh_after / t_at_1k:.3f} of the long run at scan {a.scans}, "
        f"x{t_fresh_after / t_at_end:.3f} of its end). The first {a.scans}-scan run, before the long one: "
        f"{r1['tail_median']:.3f} ms.",
        "",
        "## Along the run",
        "",
        "Median Total Iteration per block of 500 scans of the long run (ms):",
        "",
        "| scans | total iteration |",
        "| --- | --- |",
    ]
    for b in range(0, len(long_rows), 500):
        blk = long_rows[b:b + 500]
        lines.append("| %d-%d | %.3f |" % (b, b + len(blk) - 1,
                                          statistics.median(float(r["total_iteration_ms"]) for r in blk)))
    lines.append("")
    # The drift-free comparison: the state after LONG scans against the state after SHORT, on the
    # same input scans in alternating turns (see bench/long_run_pairs.cpp).
    lines += ["## Without the machine's drift", ""]
    if os.access(a.pairs_tool, os.X_OK):
        lines += [
            f"`{a.pairs_tool} RAW {a.scans * a.loops} {a.scans} 400`, {a.pair_runs} runs: two pipelines (the "
            f"default filter and map sink), one taken to scan {a.scans * a.loops} and one to scan {a.scans}, then "
            "both fed the same 400 scans in alternating turns, so the machine's speed at any moment is the same "
            "for both and only their accumulated state differs.",
            "",
            f"| run | per-scan ms after {a.scans * a.loops} scans | after {a.scans} scans | ratio of medians | median of per-turn ratios |",
            "| --- | --- | --- | --- | --- |",
        ]
        ratios = []
        for i in range(a.pair_runs):
            out = subprocess.run([a.pairs_tool, raw, str(a.scans * a.loops), str(a.scans), "400"], check=True,
                                 capture_output=True, text=True).stdout
            line = [l for l in out.splitlines() if l.startswith("result ")][0]
            v = dict(kv.split("=") for kv in line.split()[1:])
            t_long, t_short = float(v["long_ms"]), float(v["short_ms"])
            r_med, r_turn = float(v["ratio_of_medians"]), float(v["median_turn_ratio"])
            ratios.append(r_med)
            lines.append(f"| {i + 1} | {t_long:.3f} | {t_short:.3f} | x{r_med:.3f} | x{r_turn:.3f} |")
        worst = max(ratios, key=lambda r: abs(r - 1))
        lines += ["", f"Worst ratio x{worst:.3f}: {'within' if abs(worst - 1) <= 0.10 else 'NOT within'} 10 %.", ""]
    else:
        lines += [f"{a.pairs_tool} not built (cmake -S . -B build-bench -DARCFILTER_BUILD_BENCHMARKS=ON && "
                  "cmake --build build-bench --target long_run_pairs); skipped.", ""]
    write_summary("long_run.py", [
        (f"resident memory growth from scan {a.scans:,} to {a.scans * a.loops:,} (the map's)",
         f"{rss_growth / 1024:+.0f} KiB ({map_growth / 1024:+.0f} KiB)",
         f"a {a.scans}-scan simulated flight looped {a.loops} times", "`python3 scripts/long_run.py`")])
    os.makedirs(os.path.dirname(a.out) or ".", exist_ok=True)
    open(a.out, "w").write("\n".join(lines))
    print("\n".join(lines))
    if not a.work:
        shutil.rmtree(work, ignore_errors=True)

if __name__ == "__main__":
    main()
