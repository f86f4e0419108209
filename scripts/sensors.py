#!/usr/bin/env python3
"""Every filter on simulated flights of every simulated sensor (method: docs/accuracy.md).

Python 3 stdlib only. For each sensor of pcd_simulate --sensor (its usual mount), one flight of
environment 1 (seed 1, --scans scans), scored at voxel level (1 m, positive = arc) within 50 m of
the sensor and at full range, with each filter at its defaults: no sensor option is given, so
ratf and DROR run on the geometry pcd_filter measures from the first scan. The row "ratf, VLP-16
geometry given" passes --azimuth-resolution 0.2 --ring-spacing 2, the values ratf assumed before
it measured them.

A second set flies environments 1-3 with each sensor on seeds 61-64 (--seeds), on which no rule of
ratf was tuned, and scores ratf with its defaults on every flight.

Usage: python3 scripts/sensors.py [--build build] [--work /tmp/arcfilter-sensors] [--scans 400]
           [--sensors ...] [--filters ...] [--seeds 61 62 63 64]
Keeps every score in WORK/results.json (a rerun only adds what is missing); writes
OUT/sensors.md and its rows of OUT/summary.md (OUT: docs/results).
"""
import argparse
import json
import os
import subprocess
import sys
import time

from accuracy import crop_dir, run
from script_common import ROOT, git_commit, machine, voxel_f1, write_summary

ENVS = (1, 2, 3)
SENSORS = ['vlp16', 'vlp32', 'hdl64', 'os1-64', 'os1-128', 'mid360', 'avia']
FILTERS = {
    'ratf': ['--filter', 'ratf'],
    'ratf, VLP-16 geometry given': ['--filter', 'ratf', '--azimuth-resolution', '0.2', '--ring-spacing', '2'],
    'tprf': ['--filter', 'tprf'],
    'dror': ['--filter', 'dror'],
    'dsor': ['--filter', 'dsor'],
    'ror': ['--filter', 'ror'],
}


def env_key(s, env, seed, rng):
    return '%s/e%d-s%d/%s/ratf' % (s, env, seed, rng)


def simulate(a, s, env, seed, raw):
    if not os.path.isdir(raw):
        run([os.path.join(a.build, 'apps', 'pcd_simulate'), '--sensor', s, '--env', str(env), '--seed', str(seed),
             '--scans', str(a.scans), '--threads', '2', '-o', raw, '-q'])
    crop = raw + '-50m'
    if not os.path.isdir(crop):
        crop_dir(raw, crop, 50.0)
    return (('50', crop), ('full', raw))


def score(build, raw, work, args):
    out = os.path.join(work, 'out')
    subprocess.run(['rm', '-rf', out])
    metrics = out + '.json'
    run([os.path.join(build, 'apps', 'pcd_filter'), raw, '--output-dir', out, '--metrics', metrics, '-q'] + args)
    ev = json.loads(run([os.path.join(build, 'apps', 'pcd_evaluate'), '--raw', raw, '--filtered', out,
                         '--resolution', '1', '--json']))
    m = json.load(open(metrics))
    subprocess.run(['rm', '-rf', out])
    return {'voxel': ev['voxel'], 'point': ev['point'], 'sensor_geometry': m.get('sensor_geometry'), 'filter': m['filter']}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--build', default=os.path.join(ROOT, 'build'))
    ap.add_argument('--work', default='/tmp/arcfilter-sensors')
    ap.add_argument('--out', default=os.path.join(ROOT, 'docs', 'results'))
    ap.add_argument('--scans', type=int, default=400)
    ap.add_argument('--sensors', nargs='+', default=SENSORS)
    ap.add_argument('--filters', nargs='+', default=list(FILTERS))
    ap.add_argument('--seeds', nargs='+', type=int, default=[61, 62, 63, 64])
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    resfile = os.path.join(a.work, 'results.json')
    res = json.load(open(resfile)) if os.path.exists(resfile) else {}
    def add(k, d, args):
        if k in res:
            return
        t = time.time()
        res[k] = score(a.build, d, a.work, args)
        sys.stderr.write('%s voxel F1 %.1f (%.0f s)\n' % (k, res[k]['voxel']['f1'], time.time() - t))
        json.dump(res, open(resfile, 'w'), indent=1)

    for s in a.sensors:
        for rng, d in simulate(a, s, 1, 1, os.path.join(a.work, 'sim-%s-%d' % (s, a.scans))):
            for f in a.filters:
                add('%s/%s/%s' % (s, rng, f), d, FILTERS[f])
    for s in a.sensors:
        for env in ENVS:
            for seed in a.seeds:
                raw = os.path.join(a.work, 'sim-%s-e%d-s%d-%d' % (s, env, seed, a.scans))
                for rng, d in simulate(a, s, env, seed, raw):
                    add(env_key(s, env, seed, rng), d, FILTERS['ratf'])
    prov = {'command': 'python3 scripts/sensors.py ' + ' '.join(sys.argv[1:]), 'commit': git_commit(),
            'machine': machine(), 'date': time.strftime('%Y-%m-%d')}
    write_report(res, a, prov)


def manifest(a, s):
    with open(os.path.join(a.work, 'sim-%s-%d' % (s, a.scans), 'manifest.json')) as f:
        return json.load(f)


def seeds_text(seeds):
    if len(seeds) > 2 and list(seeds) == list(range(seeds[0], seeds[0] + len(seeds))):
        return '%d-%d' % (seeds[0], seeds[-1])
    return ', '.join(str(x) for x in seeds)


def envs_sum(res, a, s, envs, rng):
    """Voxel TP/FN/FP summed over the flights of envs, and the largest share of real points removed."""
    tp = fn = fp = 0
    worst = 0.0
    for env in envs:
        for seed in a.seeds:
            v = res.get(env_key(s, env, seed, rng))
            if not v:
                return None
            tp += v['voxel']['tp']
            fn += v['voxel']['fn']
            fp += v['voxel']['fp']
            p = v['point']
            worst = max(worst, 100.0 * p['fp'] / max(1, p['fp'] + p['tn']))
    return tp, fn, fp, voxel_f1(tp, fn, fp), worst


def envs_tables(res, a):
    seeds = seeds_text(a.seeds)
    lines = ['### ratf on environments 1-3', '',
             'ratf with its defaults on seeds %s of each environment (%d scans each, the sensor\'s usual mount); no '
             'rule was tuned on these seeds. Each cell is voxel F1 %% (TP / FN / FP summed over the seeds: FN = '
             'arc voxels kept, FP = real voxels lost).' % (seeds, a.scans), '']
    for rng, where in (('50', 'returns within 50 m'), ('full', 'full range')):
        lines += ['#### %s' % where[0].upper() + where[1:], '',
                  '| sensor | env 1 | env 2 | env 3 | all | real points removed, most of one flight |',
                  '|---|---|---|---|---|---|']
        for s in a.sensors:
            sums = [envs_sum(res, a, s, envs, rng) for envs in [(e,) for e in ENVS] + [ENVS]]
            cells = ['%.1f (%d / %d / %d)' % (t[3], t[0], t[1], t[2]) if t else '' for t in sums]
            cells.append('%.4f %%' % sums[-1][4] if sums[-1] else '')
            lines.append('| %s | %s |' % (s, ' | '.join(cells)))
        lines.append('')
    return lines


def write_report(res, a, prov):
    lines = ['# Every filter on every simulated sensor', '',
             'Written by `%s` (method: [docs/accuracy.md](../accuracy.md)), commit %s, %s, on %s. Every filter on '
             'one flight of environment 1 per sensor (seed 1, %d scans at 10 Hz, the sensor\'s usual mount), then '
             'ratf on every environment; voxel F1 %% at 1 m (positive = arc); no sensor option given.' % (prov['command'].strip(), prov['commit'], prov['date'],
                                                            prov['machine'], a.scans), '']
    for rng, where in (('50', 'returns within 50 m'), ('full', 'full range')):
        lines += ['### Voxel F1 %%, %s' % where, '',
                  '| filter | ' + ' | '.join(a.sensors) + ' |', '|---' * (len(a.sensors) + 1) + '|']
        for f in a.filters:
            cells = []
            for s in a.sensors:
                v = res.get('%s/%s/%s' % (s, rng, f))
                cells.append('%.1f' % v['voxel']['f1'] if v else '')
            lines.append('| %s | %s |' % (f, ' | '.join(cells)))
        lines.append('')
    lines += envs_tables(res, a)
    lines += ['### ratf at full range: real voxels lost and arc voxels removed', '',
              '| sensor | mount | points / scan | arc voxels | real voxels lost | arc voxels removed |',
              '|---|---|---|---|---|---|']
    for s in a.sensors:
        v = res.get('%s/full/ratf' % s)
        if not v:
            continue
        m = manifest(a, s)
        c = v['voxel']
        lines.append('| %s | %s | %.0f | %d | %d (%.3f %%) | %d (%.1f %%) |' % (
            m['sensor']['description'], m['sensor']['mount'], m['totals']['mean_points_per_scan'], c['tp'] + c['fn'],
            c['fp'], 100.0 * c['fp'] / max(1, c['fp'] + c['tn']), c['tp'], 100.0 * c['tp'] / max(1, c['tp'] + c['fn'])))
    lines += ['', '### The geometry pcd_filter measured (the first scan with returns, ratf at full range)', '',
              'ratf takes the azimuth step and, for R8, the 90th percentile of the ring spacing.', '',
              '| sensor | pattern | azimuth step, deg | ring spacing, deg: median (p10-p90) | tilt of the spin axis, deg | used |',
              '|---|---|---|---|---|---|']
    for s in a.sensors:
        v = res.get('%s/full/ratf' % s)
        g = v and v['sensor_geometry']
        if not g:
            continue
        if g.get('pattern') == 'rings':
            lines.append('| %s | rings | %.3f | %.3f (%.3f-%.3f) | %.2f | %s |' % (
                s, g['azimuth_step_deg'], g['ring_spacing_deg'], g['ring_spacing_p10_p90_deg'][0],
                g['ring_spacing_p10_p90_deg'][1], g['tilt_deg'], g['use']))
        else:
            lines.append('| %s | %s | %.3f (spacing) | | | %s |' % (s, g.get('pattern', ''), g.get('spacing_deg', 0.0), g['use']))
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, 'sensors.md'), 'w') as f:
        f.write('\n'.join(lines) + '\n')
    rows = []
    for rng, where in (('50', 'within 50 m'), ('full', 'full range')):
        got = [(s, envs_sum(res, a, s, ENVS, rng)) for s in a.sensors]
        if all(t for _, t in got):
            rows.append(('voxel F1 of ratf by simulated sensor, envs 1-3, %s: %s' % (where, ' / '.join(s for s, _ in got)),
                         ' / '.join('%.1f %%' % t[3] for _, t in got),
                         'envs 1-3, seeds %s, %d scans per flight' % (seeds_text(a.seeds), a.scans),
                         '`python3 scripts/sensors.py`'))
    write_summary('sensors.py', rows)


if __name__ == '__main__':
    main()
