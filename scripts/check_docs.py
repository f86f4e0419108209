#!/usr/bin/env python3
"""Checks the README and docs/ against the project itself (run by CTest as docs.*).

  options   every --option in README.md and docs/*.md exists in the --help of the tool it is
            written for (a command line names its tool; prose under a tool's heading is that
            tool's; other prose may name any tool's option)
  links     every relative link and image in README.md and docs/**/*.md resolves to a file
  results   README.md's results table is docs/results/summary.md's, row for row
  history   no tracked text file speaks of how the project was built (the words in HISTORY)
"""
import argparse
import glob
import os
import re
import subprocess
import sys

from cli_docs import TOOLS as TOOL_PAGES
from script_common import RESULTS_BEGIN, RESULTS_END, ROOT

TOOLS = [tool for tool, _ in TOOL_PAGES]
# Spelled in two halves so that this file passes its own check.
HISTORY = ['ses' + 'sion']


def doc_files():
    return [os.path.join(ROOT, 'README.md')] + sorted(glob.glob(os.path.join(ROOT, 'docs', '**', '*.md'), recursive=True))


def rel(path):
    return os.path.relpath(path, ROOT)


# ---------------------------------------------------------------- options

OPTION = re.compile(r'(?<![\w-])(--[a-z][a-z0-9-]*)')


def help_options(cmd):
    r = subprocess.run(cmd + ['--help'], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit('%s --help exited %d' % (' '.join(cmd), r.returncode))
    return set(OPTION.findall(r.stdout))


def check_options(build):
    known = {t: help_options([os.path.join(build, 'apps', t)]) for t in TOOLS}
    scripts = {}

    def script_options(name):
        if name not in scripts:
            path = os.path.join(ROOT, 'scripts', name)
            scripts[name] = help_options([sys.executable, path]) if os.path.exists(path) else None
        return scripts[name]

    # Prose outside a tool's section may name any tool's or script's option.
    anywhere = set().union(*known.values())
    for s in sorted(glob.glob(os.path.join(ROOT, 'scripts', '*.py'))):
        if 'argparse' in open(s, encoding='utf-8').read():
            anywhere |= script_options(os.path.basename(s)) or set()
    errors = []
    for path in doc_files():
        heading_tool = None
        in_code = False
        for n, line in enumerate(open(path, encoding='utf-8'), 1):
            if line.startswith('```'):
                in_code = not in_code
                continue
            m = re.match(r'#+\s+`?(\w+)', line)
            if m and not in_code:
                heading_tool = m.group(1) if m.group(1) in known else None
            # Command lines: inline code spans, and whole lines inside code blocks.
            spans = [line] if in_code else re.findall(r'`([^`]+)`', line)
            prose = line if in_code else re.sub(r'`[^`]+`', lambda s: s.group(0) if s.group(0).startswith('`--') else '', line)
            for span in spans:
                words = span.split()
                if not words:
                    continue
                prog = os.path.basename(words[0])
                if prog == 'python3' and len(words) > 1 and words[1].startswith('scripts/'):
                    have = script_options(os.path.basename(words[1]))
                    where = words[1]
                elif prog in known:
                    have, where = known[prog], prog
                else:
                    continue
                if have is None:
                    errors.append('%s:%d: %s does not exist' % (rel(path), n, where))
                    continue
                for opt in OPTION.findall(span):
                    if opt not in have:
                        errors.append('%s:%d: %s has no option %s' % (rel(path), n, where, opt))
            if in_code:
                continue
            for opt in OPTION.findall(prose):
                have = known[heading_tool] if heading_tool else anywhere
                if opt not in have:
                    errors.append('%s:%d: %s has no option %s' % (rel(path), n, heading_tool or 'no tool', opt))
    return errors


# ---------------------------------------------------------------- links

LINK = re.compile(r'!?\[[^\]]*\]\(([^)\s]+)(?:\s+"[^"]*")?\)')


def check_links():
    errors = []
    for path in doc_files():
        in_code = False
        for n, line in enumerate(open(path, encoding='utf-8'), 1):
            if line.startswith('```'):
                in_code = not in_code
            if in_code:
                continue
            for target in LINK.findall(line):
                if re.match(r'[a-z]+:', target) or target.startswith('#'):
                    continue
                file = target.split('#')[0]
                if not os.path.exists(os.path.normpath(os.path.join(os.path.dirname(path), file))):
                    errors.append('%s:%d: link to %s does not resolve' % (rel(path), n, target))
    return errors


# ---------------------------------------------------------------- results

def table_rows(text):
    return [l.rstrip() for l in text.splitlines() if l.startswith('|')]


def check_results():
    readme = open(os.path.join(ROOT, 'README.md'), encoding='utf-8').read()
    summary_path = os.path.join(ROOT, 'docs', 'results', 'summary.md')
    if RESULTS_BEGIN not in readme or RESULTS_END not in readme:
        return ['README.md: no results table between %s and %s' % (RESULTS_BEGIN, RESULTS_END)]
    block = readme.split(RESULTS_BEGIN, 1)[1].split(RESULTS_END, 1)[0]
    want = table_rows(open(summary_path, encoding='utf-8').read())
    have = table_rows(block)
    if not want:
        return ['docs/results/summary.md: no table']
    if have != want:
        diff = [r for r in want if r not in have] + [r for r in have if r not in want]
        return ['README.md: the results table differs from docs/results/summary.md (%s); run python3 scripts/summary.py'
                % ('; '.join(diff[:3]) or 'row order')]
    return []


# ---------------------------------------------------------------- history

def tracked_files():
    try:
        out = subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        return [os.path.join(ROOT, f) for f in out.split()]
    except (OSError, subprocess.CalledProcessError):
        skip = {'.git', 'build', 'out'}
        return [os.path.join(d, f) for d, dirs, files in os.walk(ROOT) for f in files
                if not (dirs.__setitem__(slice(None), [x for x in dirs if x not in skip and not x.startswith('build')]))]


def check_history():
    errors = []
    words = re.compile(r'\b(%s)' % '|'.join(HISTORY), re.I)
    for path in tracked_files():
        if path.endswith(('.png', '.pcd')) or not os.path.isfile(path):
            continue
        try:
            text = open(path, encoding='utf-8').read()
        except (UnicodeDecodeError, OSError):
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if words.search(line):
                errors.append('%s:%d: speaks of how the project was built: %s' % (rel(path), n, line.strip()[:100]))
    return errors


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('check', choices=['options', 'links', 'results', 'history', 'all'])
    ap.add_argument('--build', default=os.path.join(ROOT, 'build'), help='build directory holding apps/ (for options)')
    a = ap.parse_args()
    checks = {'options': lambda: check_options(a.build), 'links': check_links, 'results': check_results,
              'history': check_history}
    errors = []
    for name, fn in checks.items():
        if a.check in (name, 'all'):
            errors += fn()
    for e in errors:
        print(e)
    sys.exit(1 if errors else 0)


if __name__ == '__main__':
    main()
