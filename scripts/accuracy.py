#!/usr/bin/env python3
"""Accuracy matrix of every filter x every data set (method: docs/accuracy.md).

Python 3 stdlib only. Runs the project's own tools:
  pcd_simulate  labelled VLP-16 flights (env 1-3, several seeds),
  pcd_filter    each filter (and ratf ablations) with --output-dir,
  pcd_evaluate  voxel and point confusion at --resolution 1 (positive = arc).
Data sets:
  sim-50    flights cropped to returns within 50 m of the sensor (the crop is applied to the raw
            scans before filtering, so filtering and scoring see the same points),
  sim-full  the same flights at full range (100 m),
  kitti     ../shared/data/kitti00 with injected airborne particles (label 1; 1-4 frames each,
            0.1 m jitter, isolated), scored as "real voxels lost" = FP / (FP + TN) and arc recall,
  wads      ../shared/data/wads36, each frame filtered alone (single scan), point level F1.

Usage: python3 scripts/accuracy.py [--build build] [--work /tmp/arcfilter-accuracy] [--envs 1 2 3]
           [--seeds 1 2 3] [--scans 400] [--filters ...] [--no-ablations] [--sets sim kitti wads]
Keeps every score in WORK/results.json (a rerun only adds what is missing), then writes the
tables to OUT/accuracy.md, the scores to OUT/accuracy.json and its rows of OUT/summary.md
(OUT: docs/results). --report rewrites them from OUT/accuracy.json without running anything.
"""
import argparse
import json
import math
import os
import random
import struct
import subprocess
import sys
import time

from script_common import ROOT, git_commit, machine, voxel_f1, write_summary

TYPES = {('F', 4): 'f', ('F', 8): 'd', ('U', 1): 'B', ('U', 2): 'H', ('U', 4): 'I',
         ('I', 1): 'b', ('I', 2): 'h', ('I', 4): 'i'}


def read_pcd(path):
    """Binary PCD -> (header lines, field names, struct format, list of tuples)."""
    with open(path, 'rb') as f:
        data = f.read()
    header, pos = [], 0
    while True:
        end = data.index(b'\n', pos)
        line = data[pos:end].decode('ascii').strip()
        pos = end + 1
        header.append(line)
        if line.startswith('DATA'):
            break
    h = {l.split()[0]: l.split()[1:] for l in header if l and not l.startswith('#')}
    if h['DATA'][0] != 'binary':
        raise ValueError(path + ': only binary PCD is supported')
    fmt = '<' + ''.join(TYPES[(t, int(s))] * int(c) for t, s, c in zip(h['TYPE'], h['SIZE'], h['COUNT']))
    n = int(h['POINTS'][0])
    size = struct.calcsize(fmt)
    pts = [struct.unpack_from(fmt, data, pos + i * size) for i in range(n)]
    return header, h['FIELDS'], fmt, pts


def write_pcd(path, header, fmt, pts, fields=None, types=None):
    out = []
    for l in header:
        k = l.split()[0] if l else ''
        if k in ('WIDTH', 'POINTS'):
            l = '%s %d' % (k, len(pts))
        elif k == 'HEIGHT':
            l = 'HEIGHT 1'
        elif k == 'FIELDS' and fields:
            l = 'FIELDS ' + ' '.join(fields)
        elif k in ('SIZE', 'TYPE', 'COUNT') and types:
            l = k + ' ' + types[k]
        out.append(l)
    with open(path, 'wb') as f:
        f.write(('\n'.join(out) + '\n').encode('ascii'))
        f.write(b''.join(struct.pack(fmt, *p) for p in pts))


def crop_dir(src, dst, max_range):
    """Keep returns within max_range of the sensor (points are in the sensor frame)."""
    os.makedirs(dst, exist_ok=True)
    for name in sorted(os.listdir(src)):
        if not name.endswith('.pcd'):
            continue
        header, fields, fmt, pts = read_pcd(os.path.join(src, name))
        r2 = max_range * max_range
        keep = [p for p in pts if p[0] * p[0] + p[1] * p[1] + p[2] * p[2] <= r2]
        write_pcd(os.path.join(dst, name), header, fmt, keep)


def quat_rot(q):
    w, x, y, z = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]


def inject_kitti(src, dst, seed=1, per_frame=20):
    """KITTI frames (x y z) -> x y z intensity label with isolated airborne particles (label 1).

    Each particle: a world position 3-40 m from the sensor, 0.5-15 m above the sensor, alive
    1-4 frames (uniform), jittered 0.1 m per frame; written in each frame's sensor frame.
    """
    os.makedirs(dst, exist_ok=True)
    rng = random.Random(seed)
    names = sorted(n for n in os.listdir(src) if n.endswith('.pcd'))
    alive = []  # [world xyz, frames left]
    for name in names:
        header, fields, fmt, pts = read_pcd(os.path.join(src, name))
        vp = next(l for l in header if l.startswith('VIEWPOINT')).split()[1:]
        t = [float(v) for v in vp[:3]]
        R = quat_rot([float(v) for v in vp[3:7]])
        for _ in range(per_frame):
            a, r, h = rng.uniform(0, 2 * math.pi), rng.uniform(3, 40), rng.uniform(0.5, 15)
            local = (r * math.cos(a), r * math.sin(a), h)
            world = [t[i] + sum(R[i][j] * local[j] for j in range(3)) for i in range(3)]
            alive.append([world, rng.randint(1, 4)])
        out = [(p[0], p[1], p[2], 20.0, 0) for p in pts if all(math.isfinite(v) for v in p[:3])]
        nxt = []
        for w, left in alive:
            wj = [w[i] + rng.gauss(0, 0.1) for i in range(3)]
            d = [wj[i] - t[i] for i in range(3)]
            loc = [sum(R[j][i] * d[j] for j in range(3)) for i in range(3)]  # R^T d
            out.append((loc[0], loc[1], loc[2], 5.0, 1))
            if left > 1:
                nxt.append([w, left - 1])
        alive = nxt
        types = {'SIZE': '4 4 4 4 4', 'TYPE': 'F F F F U', 'COUNT': '1 1 1 1 1'}
        write_pcd(os.path.join(dst, name), header, '<ffffI', out, ['x', 'y', 'z', 'intensity', 'label'], types)


def run(cmd):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.stderr.write(' '.join(cmd) + '\n' + r.stderr)
        raise SystemExit(1)
    return r.stdout


FILTERS = {
    'lior': ['--filter', 'lior'],
    'ror': ['--filter', 'ror'],
    'tprf': ['--filter', 'tprf'],
    'dror': ['--filter', 'dror'],
    'dsor': ['--filter', 'dsor'],
    'ratf': ['--filter', 'ratf'],
    'ratf-R1': ['--filter', 'ratf', '--ratf-without', 'support'],
    'ratf-R2': ['--filter', 'ratf', '--ratf-without', 'persistence'],
    'ratf-R3': ['--filter', 'ratf', '--ratf-without', 'confirmation'],
    'ratf+R4': ['--filter', 'ratf', '--ratf-with', 'free-space'],  # R4 is opt-in
    'ratf-R5': ['--filter', 'ratf', '--ratf-without', 'reach'],
    'ratf-R6': ['--filter', 'ratf', '--ratf-without', 'map-support'],
    'ratf-R6shape': ['--filter', 'ratf', '--ratf-without', 'map-shape'],
    'ratf-R7': ['--filter', 'ratf', '--ratf-without', 'weak'],
    'ratf-R8': ['--filter', 'ratf', '--ratf-without', 'ring-support'],
    'ratf-R9': ['--filter', 'ratf', '--ratf-without', 'gap-support'],
    'ratf-R10': ['--filter', 'ratf', '--ratf-without', 'track-support'],
    'ratf-R11': ['--filter', 'ratf', '--ratf-without', 'mount-support'],
    'ratf-R12': ['--filter', 'ratf', '--ratf-without', 'shadow-support'],
}
# One rule changed at a time: the default's rules switched off, the opt-in R4 switched on.
ABLATIONS = ['ratf-R1', 'ratf-R2', 'ratf-R3', 'ratf+R4', 'ratf-R5', 'ratf-R6', 'ratf-R6shape', 'ratf-R7', 'ratf-R8', 'ratf-R9', 'ratf-R10', 'ratf-R11', 'ratf-R12']


def filter_and_score(build, raw, work, name, extra=()):
    out = os.path.join(work, 'out-' + name)
    subprocess.run(['rm', '-rf', out])
    metrics = out + '.json'
    run([os.path.join(build, 'apps', 'pcd_filter'), raw, '--output-dir', out, '--metrics', metrics, '-q']
        + FILTERS[name] + list(extra))
    ev = json.loads(run([os.path.join(build, 'apps', 'pcd_evaluate'), '--raw', raw, '--filtered', out,
                         '--resolution', '1', '--json']))
    m = json.load(open(metrics))
    ev['ms_per_scan'] = m['timing_ms']['total_iteration']['mean'] if m['timing_ms']['total_iteration'] else None
    subprocess.run(['rm', '-rf', out])
    return ev


def main():
    ap = argparse.ArgumentParser(description='Accuracy of every filter on every data set.')
    ap.add_argument('--build', default=os.path.join(ROOT, 'build'), help='build directory holding apps/')
    ap.add_argument('--work', default='/tmp/arcfilter-accuracy', help='scratch folder; keeps results.json between runs')
    ap.add_argument('--out', default=os.path.join(ROOT, 'docs', 'results'), help='where the tables go')
    ap.add_argument('--envs', type=int, nargs='+', default=[1, 2, 3])
    ap.add_argument('--seeds', type=int, nargs='+', default=[1, 2, 3])
    ap.add_argument('--scans', type=int, default=400, help='scans per simulated flight (10 Hz)')
    ap.add_argument('--filters', nargs='+', default=['lior', 'ror', 'tprf', 'dror', 'dsor', 'ratf', 'ratf+R4'])
    ap.add_argument('--no-ablations', dest='ablations', action='store_false', help='skip the ratf ablations')
    ap.add_argument('--ablation-seeds', type=int, nargs='+', default=[1], help='seeds the ablations run on')
    ap.add_argument('--sets', nargs='+', default=['sim', 'kitti', 'wads'])
    ap.add_argument('--report', action='store_true', help='only rewrite the tables from OUT/accuracy.json')
    ap.add_argument('--shared', default=os.path.join(ROOT, '..', 'shared', 'data'))
    a = ap.parse_args()
    if a.report:
        src = json.load(open(os.path.join(a.out, 'accuracy.json')))
        write_report(src['results'], a, src['provenance'])
        return
    os.makedirs(a.work, exist_ok=True)
    res = {}
    resfile = os.path.join(a.work, 'results.json')
    if os.path.exists(resfile):
        res = json.load(open(resfile))

    def save():
        json.dump(res, open(resfile, 'w'), indent=1)

    abl = ABLATIONS if a.ablations else []
    if 'sim' in a.sets:
        for env in a.envs:
            for seed in a.seeds:
                raw = os.path.join(a.work, 'sim-e%d-s%d' % (env, seed))
                if not os.path.isdir(raw):
                    run([os.path.join(a.build, 'apps', 'pcd_simulate'), '--env', str(env), '--seed', str(seed),
                         '--scans', str(a.scans), '-o', raw, '-q'])
                crop = raw + '-50m'
                if not os.path.isdir(crop):
                    crop_dir(raw, crop, 50.0)
                names = a.filters + (abl if (a.ablation_seeds is None or seed in a.ablation_seeds) else [])
                for rng, d in (('50', crop), ('full', raw)):
                    for f in names:
                        k = 'sim-%s/e%d/s%d/%s' % (rng, env, seed, f)
                        if k in res:
                            continue
                        t = time.time()
                        res[k] = filter_and_score(a.build, d, a.work, f)
                        sys.stderr.write('%s voxel F1 %.1f (%.0fs)\n' % (k, res[k]['voxel']['f1'], time.time() - t))
                        save()
    # The real sets live in ../shared, beside a clone of the project: without it they are skipped.
    for name, folder in (('kitti', 'kitti00'), ('wads', 'wads36')):
        if name in a.sets and not os.path.isdir(os.path.join(a.shared, folder)):
            sys.stderr.write('accuracy.py: skipping %s: %s is absent\n' % (name, os.path.join(a.shared, folder)))
            a.sets = [x for x in a.sets if x != name]
    if 'kitti' in a.sets:
        raw = os.path.join(a.work, 'kitti-inj')
        if not os.path.isdir(raw):
            inject_kitti(os.path.join(a.shared, 'kitti00'), raw)
        for f in a.filters + abl:
            k = 'kitti/%s' % f
            if k not in res:
                # No sensor option: ratf and DROR measure the HDL-64E's sampling from the frames.
                res[k] = filter_and_score(a.build, raw, a.work, f, [])
                sys.stderr.write('%s real voxels lost %d\n' % (k, res[k]['voxel']['fp']))
                save()
    if 'wads' in a.sets:
        src = os.path.join(a.shared, 'wads36')
        for f in a.filters:
            k = 'wads/%s' % f
            if k in res:
                continue
            tot = {'tp': 0, 'fn': 0, 'fp': 0, 'tn': 0}
            for name in sorted(n for n in os.listdir(src) if n.endswith('.pcd')):
                one = os.path.join(a.work, 'wads-one')
                subprocess.run(['rm', '-rf', one])
                os.makedirs(one)
                os.symlink(os.path.join(os.path.abspath(src), name), os.path.join(one, name))
                ev = filter_and_score(a.build, one, a.work, f, ['--buffer-scans', '1'])
                for c in tot:
                    tot[c] += ev['point'][c]
            p = tot['tp'] / max(1, tot['tp'] + tot['fp'])
            r = tot['tp'] / max(1, tot['tp'] + tot['fn'])
            tot['f1'] = 100 * 2 * p * r / (p + r) if p + r > 0 else 0.0
            tot['precision'], tot['recall'] = 100 * p, 100 * r
            res[k] = {'point': tot}
            sys.stderr.write('%s point F1 %.1f\n' % (k, tot['f1']))
            save()
    prov = {'command': 'python3 scripts/accuracy.py ' + ' '.join(sys.argv[1:]), 'commit': git_commit(),
            'machine': machine(), 'date': time.strftime('%Y-%m-%d')}
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, 'accuracy.json'), 'w') as f:
        json.dump({'provenance': prov, 'results': res}, f, indent=1)
    write_report(res, a, prov)


def write_report(res, a, prov):
    """OUT/accuracy.md and this script's rows of OUT/summary.md."""
    text = ('# Accuracy of every filter on every data set\n\n'
            'Written by `%s` (method: [docs/accuracy.md](../accuracy.md)), commit %s, %s, on %s. '
            'Time per scan is measured by the benchmarks ([speed.md](speed.md)), not here.\n'
            % (prov['command'].strip(), prov['commit'], prov['date'], prov['machine']) + report(res, a) + '\n')
    with open(os.path.join(a.out, 'accuracy.md'), 'w') as f:
        f.write(text)
    write_summary('accuracy.py', summary_rows(res, a))


def summed(res, rng, env, seeds, f):
    c = {'tp': 0, 'fn': 0, 'fp': 0}
    for sd in seeds:
        v = res.get('sim-%s/e%d/s%d/%s' % (rng, env, sd, f))
        if v:
            for q in c:
                c[q] += v['voxel'][q]
    return voxel_f1(c['tp'], c['fn'], c['fp'])


def summary_rows(res, a):
    cmd = '`python3 scripts/accuracy.py`'
    flights = '%d environments x %d seeds x %d scans, simulated' % (len(a.envs), len(a.seeds), a.scans)
    rows = []
    for rng, where in (('50', 'within 50 m'), ('full', 'full range')):
        for f, who in (('ratf', 'ratf'), ('tprf', "the paper's TPRF")):
            if all(('sim-%s/e%d/s%d/%s' % (rng, e, s, f)) in res for e in a.envs for s in a.seeds):
                rows.append(('voxel F1 of %s, %s, env %s' % (who, where, ' / '.join(str(e) for e in a.envs)),
                             ' / '.join('%.1f %%' % summed(res, rng, e, a.seeds, f) for e in a.envs), flights, cmd))
    kit = [(f, res['kitti/' + f]['voxel']) for f in ('ratf', 'tprf', 'ror') if 'kitti/' + f in res]
    if kit:
        rows.append(('real voxels lost on real frames: ' + ' / '.join(f for f, _ in kit),
                     ' / '.join('%.2f %%' % (100.0 * v['fp'] / max(1, v['fp'] + v['tn'])) for _, v in kit),
                     'KITTI 00, 20 frames, HDL-64E', cmd))
        rows.append(('injected particle voxels removed: ' + ' / '.join(f for f, _ in kit),
                     ' / '.join('%.1f %%' % v['recall'] for _, v in kit), 'KITTI 00 with 20 particles per frame', cmd))
    wads = [(f, res['wads/' + f]['point']) for f in ('ratf', 'dror', 'dsor') if 'wads/' + f in res]
    if wads:
        rows.append(('point F1 on falling snow, each frame alone: ' + ' / '.join(f for f, _ in wads),
                     ' / '.join('%.1f %%' % v['f1'] for _, v in wads), 'WADS 36, 10 frames, 32 beams', cmd))
    return rows


def report(res, a):
    """Markdown tables from the results."""
    out = []
    names = a.filters + [n for n in ABLATIONS if n not in a.filters]
    for rng in ('50', 'full'):
        out.append('\n### Simulated flights, %s: voxel F1 %% (TP/FN/FP summed over seeds)\n' %
                   ('returns within 50 m' if rng == '50' else 'full range (100 m)'))
        out.append('| filter | ' + ' | '.join('env %d' % e for e in a.envs) + ' |')
        out.append('|---' * (len(a.envs) + 1) + '|')
        for f in names:
            cells = []
            for e in a.envs:
                c = {'tp': 0, 'fn': 0, 'fp': 0}
                n = 0
                for sd in a.seeds:
                    v = res.get('sim-%s/e%d/s%d/%s' % (rng, e, sd, f))
                    if v:
                        n += 1
                        for q in c:
                            c[q] += v['voxel'][q]
                if n == 0:
                    cells.append('-')
                    continue
                f1 = voxel_f1(c['tp'], c['fn'], c['fp'])
                cells.append('%.1f (%d/%d/%d, %d seeds)' % (f1, c['tp'], c['fn'], c['fp'], n))
            if all(x == '-' for x in cells):
                continue
            out.append('| %s | %s |' % (f, ' | '.join(cells)))
    out.append('\n### KITTI 00 (20 frames) with injected particles: real voxels lost, arc voxel recall\n')
    out.append('| filter | real voxels lost | % of real voxels | arc voxels removed (recall %) |')
    out.append('|---|---|---|---|')
    for f in names:
        v = res.get('kitti/%s' % f)
        if v:
            x = v['voxel']
            out.append('| %s | %d | %.3f | %d of %d (%.1f) |' % (f, x['fp'], 100.0 * x['fp'] / max(1, x['fp'] + x['tn']),
                                                         x['tp'], x['tp'] + x['fn'], x['recall']))
    out.append('\n### WADS sequence 36 (10 frames), each frame alone: point level\n')
    out.append('| filter | precision % | recall % | F1 % |')
    out.append('|---|---|---|---|')
    for f in names:
        v = res.get('wads/%s' % f)
        if v:
            x = v['point']
            out.append('| %s | %.1f | %.1f | %.1f |' % (f, x['precision'], x['recall'], x['f1']))
    return '\n'.join(out)


if __name__ == '__main__':
    main()
