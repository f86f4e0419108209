#!/usr/bin/env python3
"""Speed of the filters and the map sink against stock PCL and OctoMap, measured in one run.

Builds bench_filters (Google Benchmark) into BUILD (-DARCFILTER_BUILD_BENCHMARKS=ON), runs it with
repetitions, and writes the medians, with each baseline measured in the same run, to
OUT/speed.md and this script's rows of OUT/summary.md (OUT: docs/results). The benchmark itself
checks that the fast paths decide exactly as the baselines (it prints how many scans differ).

usage: python3 scripts/bench.py [--build build-bench] [--repetitions 3] [--min-time 0.3]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

from script_common import ROOT, git_commit, machine, write_summary

DATA = {'vlp16': 'VLP-16-like scan', 'kitti': 'KITTI frame'}
PAIRS = [  # (what, baseline name, baseline label, ours name, ours label)
    ('TPRF iteration, 1 thread', 'TPRF/{}/pcl_kdtree', 'the rule on `pcl::KdTreeFLANN`', 'TPRF/{}/grid_t1', 'voxel-grid path'),
    ('TPRF iteration, 2 threads', 'TPRF/{}/pcl_kdtree', 'the rule on `pcl::KdTreeFLANN`', 'TPRF/{}/grid_t2', 'voxel-grid path'),
    ('ROR', 'ROR/{}/pcl_RadiusOutlierRemoval', '`pcl::RadiusOutlierRemoval`', 'ROR/{}/grid_t1', '`arcfilter::ROR`'),
    ('map update', 'Map/{}/updateNode_per_point', '`updateNode` per kept point', 'Map/{}/batch_sink', '`OctoMapBatchSink` (M = 2)'),
]


def run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        sys.exit('bench.py: %s failed (%d): %s' % (' '.join(cmd), r.returncode, r.stderr.strip()[-500:]))
    return r.stdout


def main():
    ap = argparse.ArgumentParser(description='Speed of the filters and the map sink, baselines in the same run.')
    ap.add_argument('--build', default=os.path.join(ROOT, 'build-bench'), help='benchmark build directory')
    ap.add_argument('--out', default=os.path.join(ROOT, 'docs', 'results'), help='where speed.md goes')
    ap.add_argument('--repetitions', type=int, default=3)
    ap.add_argument('--min-time', type=float, default=0.3, help='seconds per benchmark and repetition')
    a = ap.parse_args()

    run(['cmake', '-S', ROOT, '-B', a.build, '-DCMAKE_BUILD_TYPE=Release', '-DARCFILTER_BUILD_BENCHMARKS=ON',
         '-DARCFILTER_BUILD_TESTS=OFF'])
    run(['cmake', '--build', a.build, '-j', str(os.cpu_count() or 2), '--target', 'bench_filters'])
    with tempfile.TemporaryDirectory() as tmp:
        js = os.path.join(tmp, 'bench.json')
        console = run([os.path.join(a.build, 'bench', 'bench_filters'), '--benchmark_min_time=%g' % a.min_time,
                       '--benchmark_repetitions=%d' % a.repetitions, '--benchmark_report_aggregates_only=true',
                       '--benchmark_out=' + js, '--benchmark_out_format=json'])
        data = json.load(open(js))
    median, tail = {}, {}
    for b in data['benchmarks']:
        if b.get('aggregate_name') == 'median':
            name = b['run_name'] if 'run_name' in b else b['name'].rsplit('_median', 1)[0]
            if name.endswith('/real_time'):  # UseRealTime() adds it
                name = name[:-len('/real_time')]
            median[name] = b['real_time']
            if 'max_over_median' in b:
                tail[name] = b['max_over_median']
    checks = [l for l in console.splitlines() if 'scans differ' in l]

    cmd = 'python3 scripts/bench.py --repetitions %d --min-time %g' % (a.repetitions, a.min_time)
    out = ['# Speed against stock PCL and OctoMap', '',
           'Written by `%s`, commit %s, %s, on %s. Medians of %d repetitions, ms per scan; each baseline is '
           'measured in the same run, and the ratio is baseline / arcfilter.' % (
               cmd, git_commit(), time.strftime('%Y-%m-%d'), machine(), a.repetitions), '',
           '| data | what | baseline | ms | arcfilter | ms | ratio |', '| --- | --- | --- | --- | --- | --- | --- |']
    rows = []
    for what, base, base_label, ours, ours_label in PAIRS:
        for d, label in DATA.items():
            b, o = median.get(base.format(d)), median.get(ours.format(d))
            if b is None or o is None:
                continue
            out.append('| %s | %s | %s | %.3g | %s | %.3g | %.1fx |' % (label, what, base_label, b, ours_label, o, b / o))
            if what in ('TPRF iteration, 1 thread', 'ROR', 'map update'):
                rows.append((d, what, b / o))
    out += ['', '| data | ratf per scan, 1 thread (ms) | max / median iteration |', '| --- | --- | --- |']
    for d, label in DATA.items():
        t = median.get('RATF/%s/t1' % d)
        if t is not None:
            out.append('| %s | %.3g | %.2f |' % (label, t, tail.get('RATF/%s/t1' % d, float('nan'))))
    rc_b, rc_r = median.get('Map/vlp16/batch_sink'), median.get('Map/vlp16/batch_sink_raycast')
    if rc_b is not None and rc_r is not None:
        out += ['', '`--raycast` adds %.2f ms per VLP-16-like scan to the map update (%.3g against %.3g ms).' % (
            rc_r - rc_b, rc_r, rc_b)]
    out += ['', 'Decisions of the fast paths against the baselines, checked by the benchmark on every scan:', '']
    out += ['- ' + c for c in checks]
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, 'speed.md'), 'w') as f:
        f.write('\n'.join(out) + '\n')

    summary = []
    cmd_cell = '`python3 scripts/bench.py`'
    for d, label in DATA.items():
        r = {what: ratio for dd, what, ratio in rows if dd == d}
        if r:
            summary.append(('speed-up over stock PCL / OctoMap: TPRF, ROR, map update',
                            ' / '.join('%.1fx' % r[w] for w in ('TPRF iteration, 1 thread', 'ROR', 'map update') if w in r),
                            '%s, 1 thread' % label, cmd_cell))
        t = median.get('RATF/%s/t1' % d)
        if t is not None:
            summary.append(('ratf time per scan', '%.2f ms' % t, '%s, 1 thread' % label, cmd_cell))
    write_summary('bench.py', summary)


if __name__ == '__main__':
    main()
