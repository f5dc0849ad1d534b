"""Runs labelmesh on every case of hostile_inputs.py and checks how it fails (issue 19, item 8).

usage: python3 run_fuzz.py LABELMESH WORK_DIR [--seed N] [--cases N] [--only PATTERN]...
                           [--keep] [--jobs 1|2] [--timeout S] [--json FILE]

Every case runs in WORK_DIR/CASE/ (inputs in in/, a fresh empty out/ as the output directory and
the working directory, stdout, stderr and cmd.sh beside them) with --quiet, a wall-clock timeout,
an address-space limit and no core files. Passing cases' directories are removed unless --keep;
failing ones stay for a look. See README.md for what is asserted. Exit status 1 if any case
fails, 2 on bad usage.
"""
import argparse
import fnmatch
import hashlib
import json
import os
import resource
import shlex
import shutil
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import hostile_inputs as hi  # noqa: E402

ERROR_PREFIX = 'labelmesh: error: '
# Signs of a crash that a handler turned into a plain exit status.
CRASH_WORDS = ('terminate called', 'Segmentation fault', 'core dumped', 'Aborted', 'what():',
               'AddressSanitizer', 'Stacktrace', 'stack smashing')


def snapshot(root):
    """{relative path: sha256, 'dir' or 'link -> target'} of everything under root."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            path = os.path.join(dirpath, name)
            rel = os.path.relpath(path, root)
            if os.path.islink(path):
                out[rel] = 'link -> ' + os.readlink(path)
            elif os.path.isdir(path):
                out[rel] = 'dir'
            else:
                with open(path, 'rb') as f:
                    out[rel] = hashlib.sha256(f.read()).hexdigest()
    return out


def tree_size(root):
    return sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(root) for f in fs)


class Run:
    """One case on disk and its process."""

    def __init__(self, case, work, labelmesh):
        self.case = case
        self.dir = os.path.join(work, case.name)
        self.in_dir = os.path.join(self.dir, 'in')
        self.out_dir = os.path.join(self.dir, 'out')
        if os.path.lexists(self.dir):
            shutil.rmtree(self.dir)
        os.makedirs(self.in_dir)
        os.makedirs(self.out_dir)
        case.write(self.in_dir)
        self.before = snapshot(self.in_dir)
        self.input_bytes = tree_size(self.in_dir)
        sub = lambda a: a.replace('{in}', self.in_dir).replace('{out}', self.out_dir)
        args = [sub(a) for a in case.args]
        # --quiet right after the command, so a case's own options come last
        args = args[:1] + ['--quiet'] + args[1:] if args[:1] == ['mesh'] else args + ['--quiet']
        self.argv = [labelmesh] + args
        self.output = sub(case.output) if case.output else None
        with open(os.path.join(self.dir, 'cmd.sh'), 'w') as f:
            f.write('# %s (%s)\ncd %s && %s\n' % (case.name, case.expect, shlex.quote(
                self.out_dir), ' '.join(shlex.quote(a) for a in self.argv)))
        self.proc = None
        self.start_error = None
        self.seconds = 0.0
        self.timed_out = False
        self.status = None
        self.rusage = None

    def start(self, limit_bytes):
        def limits():
            # runs in the child between fork and exec
            resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))
            resource.setrlimit(resource.RLIMIT_CORE, (0, 0))

        self.stdout = open(os.path.join(self.dir, 'stdout'), 'wb')
        self.stderr = open(os.path.join(self.dir, 'stderr'), 'wb')
        self.started = time.monotonic()
        self.proc = subprocess.Popen(self.argv, cwd=self.out_dir, stdin=subprocess.DEVNULL,
                                     stdout=self.stdout, stderr=self.stderr,
                                     preexec_fn=limits, start_new_session=True)

    def kill_group(self):
        # the case runs in its own session: this ends it and anything it started
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass

    def finished(self, status, rusage):
        self.status = status
        self.rusage = rusage
        self.seconds = time.monotonic() - self.started
        self.proc.returncode = os.waitstatus_to_exitcode(status)  # Popen must not wait again
        self.kill_group()
        self.stdout.close()
        self.stderr.close()


def stable_copy(binary, work):
    """A private copy of the binary, taken once it has not changed for 2 s: the build tree's
    binary may be relinked while the cases run (ETXTBSY, or half the cases on a new binary)."""
    copy = os.path.join(work, 'labelmesh-under-test')
    for _ in range(300):
        before = os.stat(binary)
        time.sleep(2)
        after = os.stat(binary)
        if (before.st_mtime_ns, before.st_size) == (after.st_mtime_ns, after.st_size):
            shutil.copy2(binary, copy + '.part')
            os.replace(copy + '.part', copy)
            if os.stat(binary).st_mtime_ns == after.st_mtime_ns:
                return copy
    raise SystemExit('run_fuzz: %s keeps changing' % binary)


def run_all(runs, jobs, timeout, limit_bytes, progress):
    """Runs the cases, at most `jobs` at once, reaping them with wait4 for their peak RSS."""
    pending = list(runs)
    active = {}
    while pending or active:
        while pending and len(active) < jobs:
            r = pending.pop(0)
            try:
                r.start(limit_bytes)
            except OSError as e:
                r.start_error = str(e)
                progress(r)
                continue
            active[r.proc.pid] = r
        try:
            pid, status, rusage = os.wait4(-1, os.WNOHANG)
        except ChildProcessError:
            pid = 0
        if pid in active:
            r = active.pop(pid)
            r.finished(status, rusage)
            progress(r)
            continue
        now = time.monotonic()
        for r in active.values():
            if not r.timed_out and now - r.started > timeout:
                r.timed_out = True
                r.kill_group()
        time.sleep(0.01)


def listing(root):
    return sorted(os.path.relpath(os.path.join(d, f), root)
                  for d, dirs, fs in os.walk(root) for f in fs + dirs)


def check(r, rss_bound_mb):
    """What is wrong with a finished run: a list of (cause, detail)."""
    if r.start_error:
        return [('cannot start', r.start_error)]
    problems = []
    case = r.case
    code = r.proc.returncode
    with open(os.path.join(r.dir, 'stderr'), 'rb') as f:
        err = f.read().decode('utf-8', 'replace')
    with open(os.path.join(r.dir, 'stdout'), 'rb') as f:
        out = f.read()
    # lines end in '\n' only: str.splitlines would also split at \x0b, \x1c, ... that a message
    # quoting a binary file may hold
    lines = err.split('\n')
    if lines and lines[-1] == '':
        lines.pop()
    first = lines[0][:160] if lines else ''
    error_lines = [l for l in lines if l.startswith(ERROR_PREFIX)]
    clean_error = len(lines) == 1 and len(error_lines) == 1

    if r.timed_out:
        problems.append(('timeout', 'killed after %.0f s' % r.seconds))
    elif code < 0:
        problems.append(('crash ' + signal.Signals(-code).name, first))
    elif code >= 128:
        problems.append(('crash exit %d' % code, first))
    elif any(w in err for w in CRASH_WORDS):
        problems.append(('crash message', first))
    peak_mb = r.rusage.ru_maxrss / 1024.0 if r.rusage else 0
    if r.input_bytes < 1 << 20 and peak_mb > rss_bound_mb:
        problems.append(('memory', 'peak RSS %.0f MB > %d MB' % (peak_mb, rss_bound_mb)))
    temps = [p for p in listing(r.in_dir) + listing(r.out_dir) if '.tmp-' in p]
    if temps:
        problems.append(('temporaries', ' '.join(temps[:5])))
    after = snapshot(r.in_dir)
    changed = sorted(k for k in set(r.before) | set(after) if r.before.get(k) != after.get(k))
    if changed:
        problems.append(('input changed', ' '.join(changed[:5])))
    cores = [p for p in listing(r.out_dir) if os.path.basename(p).startswith('core')]
    if cores:
        problems.append(('core file', ' '.join(cores)))
    if any(c == 'timeout' or c.startswith('crash') for c, _ in problems):
        return problems  # what it printed or left says little more

    left = listing(r.out_dir)
    mesh_ok = code == 0 and r.output and os.path.isfile(r.output) and \
        os.path.getsize(r.output) > 0
    if case.expect == hi.MUST_FAIL:
        if code == 0:
            problems.append(('exit 0', 'left ' + (' '.join(left[:4]) or 'nothing')))
        elif not clean_error:
            problems.append(('stderr', '%d lines, %d error lines: %s' % (
                len(lines), len(error_lines), first or '(empty)')))
        elif case.names and not any("'" in first and os.path.basename(n) in first
                                    for n in case.names):
            problems.append(('error names no input', first))
        if code != 0 and left:
            problems.append(('left files', ' '.join(left[:5])))
        if out:
            problems.append(('stdout', out[:80].decode('utf-8', 'replace').strip()))
    elif case.expect == hi.MAY_SUCCEED:
        if code == 0:
            if r.output and not mesh_ok:
                problems.append(('exit 0 without a mesh', 'left ' + ' '.join(left[:4])))
        else:
            if not clean_error:
                problems.append(('stderr', '%d lines, %d error lines: %s' % (
                    len(lines), len(error_lines), first or '(empty)')))
            if left:
                problems.append(('left files', ' '.join(left[:5])))
    else:  # MUST_SUCCEED
        if code != 0:
            problems.append(('base does not mesh', first or 'exit %d' % code))
        elif not mesh_ok:
            problems.append(('exit 0 without a mesh', 'left ' + ' '.join(left[:4])))
    return problems


def first_line(r):
    try:
        with open(os.path.join(r.dir, 'stderr'), 'rb') as f:
            return f.readline(400).decode('utf-8', 'replace').rstrip('\n')
    except OSError:
        return ''


def select(cases, only, count):
    if only:
        cases = [c for c in cases if any(fnmatch.fnmatchcase(c.name, p) for p in only)]
    if count and count < len(cases):
        # evenly spread, so every format keeps some cases
        step = len(cases) / float(count)
        cases = [cases[int(i * step)] for i in range(count)]
    return cases


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('labelmesh')
    p.add_argument('work_dir')
    p.add_argument('--seed', type=int, default=19)
    p.add_argument('--cases', type=int, default=0, help='run only N cases, spread evenly')
    p.add_argument('--only', action='append', default=[],
                   help='run only cases matching this glob (repeatable)')
    p.add_argument('--keep', action='store_true', help='keep passing cases\' directories too')
    p.add_argument('--jobs', type=int, default=2, choices=(1, 2))
    p.add_argument('--timeout', type=float, default=20.0, help='seconds per case')
    p.add_argument('--memory-limit', type=int, default=2048, help='RLIMIT_AS in MiB')
    p.add_argument('--rss-bound', type=int, default=500,
                   help='peak RSS bound in MB for inputs under 1 MB')
    p.add_argument('--json', help='write every result to this file')
    p.add_argument('--list', action='store_true', help='list the cases and exit')
    a = p.parse_args(argv)

    cases = select(hi.generate(a.seed), a.only, a.cases)
    if a.list:
        for c in cases:
            print('%-50s %-12s %s' % (c.name, c.expect, ' '.join(c.args)))
        return 0
    if not cases:
        print('no case matches', file=sys.stderr)
        return 2
    labelmesh = os.path.abspath(a.labelmesh)
    if not os.access(labelmesh, os.X_OK):
        print('run_fuzz: %s is not an executable' % a.labelmesh, file=sys.stderr)
        return 2
    work = os.path.abspath(a.work_dir)
    os.makedirs(work, exist_ok=True)
    labelmesh = stable_copy(labelmesh, work)

    t0 = time.monotonic()
    runs = [Run(c, work, labelmesh) for c in cases]
    results = []
    failed = []

    def progress(r):
        problems = check(r, a.rss_bound)
        r.first_stderr = first_line(r)  # for --json: the directory may go next
        results.append((r, problems))
        if problems:
            failed.append((r, problems))
            print('FAIL %s [%s]: %s' % (r.case.name, r.case.expect, '; '.join(
                '%s: %s' % pd if pd[1] else pd[0] for pd in problems)), flush=True)
        elif not a.keep:
            shutil.rmtree(r.dir, ignore_errors=True)

    run_all(runs, a.jobs, a.timeout, a.memory_limit << 20, progress)
    elapsed = time.monotonic() - t0

    # Summary: per format, then the failing cases grouped by their first cause.
    families = {}
    for r, problems in results:
        f = families.setdefault(r.case.family, [0, 0])
        f[0] += 1
        f[1] += bool(problems)
    print('\nformat        cases  failing')
    for fam, (n, bad) in families.items():
        print('%-12s %6d %8d' % (fam, n, bad))
    causes = {}
    for r, problems in failed:
        for cause in sorted(set(c for c, _ in problems)):
            causes.setdefault(cause, []).append(r.case.name)
    if causes:
        print('\nfailing cases by cause:')
        for cause, names in sorted(causes.items(), key=lambda kv: -len(kv[1])):
            print('  %s (%d): %s' % (cause, len(names), ' '.join(sorted(names))))
    peak = max((r.rusage.ru_maxrss for r, _ in results if r.rusage), default=0) / 1024.0
    print('\n%d cases, %d passed, %d failed, %.0f s, largest peak RSS %.0f MB (seed %d)' % (
        len(results), len(results) - len(failed), len(failed), elapsed, peak, a.seed))
    if a.json:
        with open(a.json, 'w') as f:
            json.dump([{'name': r.case.name, 'family': r.case.family, 'expect': r.case.expect,
                        'exit': r.proc.returncode if r.proc else None,
                        'timed_out': r.timed_out, 'seconds': round(r.seconds, 3),
                        'peak_rss_mb': round(r.rusage.ru_maxrss / 1024.0, 1) if r.rusage else 0,
                        'stderr': r.first_stderr, 'problems': problems}
                       for r, problems in results], f, indent=1)
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
