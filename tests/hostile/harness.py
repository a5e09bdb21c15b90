"""The harness of the hostile-input tests: run the command line, snapshot the directory, check one case.

Every case runs the command line in its own ``tmp_path`` (cwd): in this process through
``minefinder.cli.run`` (fast), or -- for the cases that could hang or allocate if a guard regressed (FIFOs,
devices, oversized inputs, runs that would not fit) -- as ``python -m minefinder ...`` in a subprocess with
the package taken from ``$MINEFINDER_SRC`` (default: the repository root), under an address-space limit
(``RLIMIT_AS``, 4 GiB) and a wall-clock timeout. Unless a case says otherwise it asserts:

* exit code 2, stderr exactly one line starting ``error: ``, no ``Traceback`` anywhere;
* nothing left behind and nothing changed: the directory tree (names, file types, inodes, permission
  bits, device numbers, symlink targets, file contents) is identical before and after;
* the refusal was cheap: no timeout, and (subprocess cases) peak RSS below 1 GiB.

Classes (the test ids start with them), after the sections of issue 12:

* ``c1`` data loss: device / FIFO / symlink outputs, outputs that are inputs, partial outputs;
* ``c2`` unbounded inputs: non-regular or oversized input files, expanding tables, scenes and grids that
  would allocate or run for days;
* ``c3`` tracebacks: edge values in scenes, table metadata, flags and calibration specs;
* ``c4`` silently wrong: corrupt tables, ignored flags, records contradicting their contract, numerics;
* ``c5`` unclear messages: errors without a path, BOM, control characters, huge values, spec messages.

Where the issue allows an alternative to refusing, the case accepts it explicitly: output devices may be
*written through* (exit 0, node untouched); records that contradict their contract may give exit 0 with a
non-empty ``warnings`` list in ``estimate --json``; the numerics cases accept exit 0 when the answer is
right (checked against a physical bound or a reference run) or a ``warning`` on stderr.

The test modules beside this one hold the cases, grouped by what they exercise; each registers its cases with
:func:`registrar` and runs them through :func:`check_case`.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import resource
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest

SRC = os.environ.get("MINEFINDER_SRC") or str(Path(__file__).resolve().parents[2])
MEM_LIMIT = 4 << 30            # RLIMIT_AS of every child
RSS_LIMIT = 1 << 30            # a refusal must not have needed this much memory
DEFAULT_TIMEOUT = 10.0         # a refusal takes < 2 s; a hang is a failure


# ==========================================================================================================
# running the command line
# ==========================================================================================================
def _child_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["MPLBACKEND"] = "Agg"
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.setdefault("NUMBA_CACHE_DIR", os.path.join(tempfile.gettempdir(), "minefinder-hostile-numba-cache"))
    env.pop("PYTHONWARNINGS", None)          # RuntimeWarnings must not leak; do not hide them
    env["COLUMNS"] = "200"
    return env


def _limit_memory(limit=MEM_LIMIT):
    def preexec():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    return preexec


@dataclass
class Result:
    args: list
    rc: int | None
    stdout: str
    stderr: str
    timed_out: bool
    maxrss: int           # bytes
    seconds: float

    def describe(self) -> str:
        tail = self.stderr.strip().splitlines()[-3:]
        return (f"minefinder {' '.join(map(_short, self.args))}\n  rc={self.rc} timed_out={self.timed_out} "
                f"maxrss={self.maxrss / 2**20:.0f} MiB t={self.seconds:.1f}s\n  stderr tail: {tail!r}")


def _short(a) -> str:
    a = str(a)
    return a if len(a) < 80 else a[:60] + f"...({len(a)} chars)"


def start_cli(args, cwd, *, mem=MEM_LIMIT, stdout=None, stderr=None):
    return subprocess.Popen([sys.executable, "-m", "minefinder", *map(str, args)], cwd=cwd, env=_child_env(),
                            stdin=subprocess.DEVNULL, stdout=stdout if stdout is not None else subprocess.DEVNULL,
                            stderr=stderr if stderr is not None else subprocess.PIPE,
                            preexec_fn=_limit_memory(mem), start_new_session=True)


def run_cli(args, cwd, *, timeout=DEFAULT_TIMEOUT, mem=MEM_LIMIT) -> Result:
    """Run the CLI; capture output in unlinked temporary files (never in ``cwd``); measure peak RSS."""
    args = [str(a) for a in args]
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t0 = time.monotonic()
        proc = subprocess.Popen([sys.executable, "-m", "minefinder", *args], cwd=cwd, env=_child_env(),
                                stdin=subprocess.DEVNULL, stdout=out, stderr=err,
                                preexec_fn=_limit_memory(mem), start_new_session=True)
        timed_out, status, ru = False, None, None
        deadline = t0 + timeout
        while True:
            pid, status, ru = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() > deadline:
                timed_out = True
                with suppress_gone():
                    os.killpg(proc.pid, signal.SIGKILL)
                _, status, ru = os.wait4(proc.pid, 0)
                break
            time.sleep(0.01)
        proc.returncode = os.waitstatus_to_exitcode(status)
        _reap_group(proc.pid)
        seconds = time.monotonic() - t0
        out.seek(0)
        err.seek(0)
        return Result(args, None if timed_out else proc.returncode, out.read().decode("utf-8", "replace"),
                      err.read().decode("utf-8", "replace"), timed_out, ru.ru_maxrss * 1024, seconds)


def run_inproc(args, cwd) -> Result:
    """Run ``minefinder.cli.run(args)`` in this process with ``cwd`` as working directory; capture both
    streams (Python warnings that reach stderr included)."""
    import contextlib
    import io

    from minefinder.cli import run

    args = [str(a) for a in args]
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    t0 = time.monotonic()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = run(args)
    finally:
        os.chdir(old)
    return Result(args, rc, out.getvalue(), err.getvalue(), False, 0, time.monotonic() - t0)


def _reap_group(pgid):
    """Kill whatever the child left running in its process group (loky workers of a killed run)."""
    with suppress_gone():
        os.killpg(pgid, signal.SIGKILL)


class suppress_gone:
    """Ignore the ``OSError`` of signalling a process (group) that is already gone."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return exc[0] is not None and issubclass(exc[0], (OSError, ProcessLookupError))


# ==========================================================================================================
# the directory before and after
# ==========================================================================================================
def _entry(p: Path):
    st = os.lstat(p)
    kind = stat.S_IFMT(st.st_mode)
    info = {"mode": st.st_mode, "ino": st.st_ino}
    if stat.S_ISLNK(st.st_mode):
        info["link"] = os.readlink(p)
    elif stat.S_ISREG(st.st_mode):
        info["size"] = st.st_size
        if st.st_size <= 64 << 20:
            h = hashlib.sha256()
            with open(p, "rb") as fh:
                for chunk in iter(lambda: fh.read(1 << 20), b""):
                    h.update(chunk)
            info["sha"] = h.hexdigest()
        else:
            info["mtime"] = st.st_mtime_ns
    elif kind in (stat.S_IFCHR, stat.S_IFBLK):
        info["rdev"] = st.st_rdev
    return info


def tree(root: Path) -> dict:
    out = {}
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in dirnames + filenames:
            p = Path(dirpath, name)
            out[str(p.relative_to(root))] = _entry(p)
    return out


def tree_diff(before: dict, after: dict, allowed=()) -> list[str]:
    problems = []
    for k in sorted(set(before) | set(after)):
        if any(k == a or k.startswith(a.rstrip("/") + "/") for a in allowed):
            continue
        if k not in after:
            problems.append(f"removed {k}")
        elif k not in before:
            problems.append(f"left behind {k} ({_node_kind(after[k])})")
        elif before[k] != after[k]:
            problems.append(f"changed {k}: {before[k]} -> {after[k]}")
    return problems


def _node_kind(info):
    m = info["mode"]
    return ("dir" if stat.S_ISDIR(m) else "link" if stat.S_ISLNK(m) else "fifo" if stat.S_ISFIFO(m)
            else "chardev" if stat.S_ISCHR(m) else "file")


# ==========================================================================================================
# a case: the command line to run and what it may do
# ==========================================================================================================
@dataclass
class Call:
    args: list
    expect: str = "error"          # error | error_or_warning | ok | error_or_ok
    msg_contains: tuple = ()       # substrings the error line must contain (any-of groups: tuple of tuples)
    msg_excludes: tuple = (".tmp",)
    max_stderr: int = 2000         # a one-line error longer than this is not a clear message
    allow: tuple = ()              # paths (relative) that an exit-0 run may create or change
    check_ok: Callable | None = None   # extra check of an exit-0 run: fn(tmp_path, result)
    drain: tuple = ()              # FIFOs to read from while the command runs (write-through allowed)
    timeout: float = DEFAULT_TIMEOUT
    rss_limit: int = RSS_LIMIT


@dataclass
class Case:
    cls: str
    name: str
    setup: Callable                # fn(d: Path, a: Assets, fx: dict) -> Call
    marks: tuple = ()
    needs: tuple = ()              # extra fixtures: "bombs", "signal_arrays"

    @property
    def subprocess(self) -> bool:
        """Cases a regression could turn into a hang or a huge allocation run in a bounded subprocess."""
        return self.cls == "c2" or any(k in self.name for k in ("fifo", "chardev", "numerics"))


def registrar(cases: list[Case]) -> Callable:
    """The ``case(cls, name, setup, marks=(), needs=(), slow=False)`` function of one test module, which appends
    to that module's ``cases``."""
    def case(cls, name, setup, marks=(), needs=(), slow=False):
        """Register a case; ``slow`` ones (more variants of a failure already covered by default, and the
        numerics cases, which compile and run reference simulations) need ``-m slow``."""
        slow = slow or name.startswith("numerics-")
        cases.append(Case(cls, name, setup, tuple(marks) + ((pytest.mark.slow,) if slow else ()), needs))
    return case


def strict_constant(name):
    """``parse_constant`` of :func:`json.loads` that refuses the bare ``NaN``/``Infinity`` of non-strict JSON."""
    raise ValueError(f"bare {name} in JSON output")


# ==========================================================================================================
# the parametrized test
# ==========================================================================================================
def _drain(path: Path, stop: threading.Event):
    """Read a FIFO while the command runs (so a write-through never blocks)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError:
        return
    try:
        while not stop.is_set():
            try:
                if not os.read(fd, 1 << 16):
                    time.sleep(0.005)
            except BlockingIOError:
                time.sleep(0.005)
            except OSError:
                return
    finally:
        os.close(fd)


def params(cases: list[Case]) -> list:
    """The ``pytest.param`` of each case, with the id ``<class>-<name>`` and the case's marks."""
    return [pytest.param(c, id=f"{c.cls}-{c.name}", marks=list(c.marks)) for c in cases]


PY_WARNING = re.compile(r"^\S.*:\d+: \w*Warning: ", re.M)


def _one_line_error(r: Result, call: Call) -> list[str]:
    problems = []
    lines = r.stderr.splitlines()
    if "Traceback" in r.stderr or "Traceback" in r.stdout:
        problems.append("a traceback")
    if len(lines) != 1:
        problems.append(f"{len(lines)} stderr lines instead of one")
    elif not lines[0].startswith("error: "):
        problems.append("stderr does not start with 'error: '")
    if len(r.stderr) > call.max_stderr:
        problems.append(f"stderr is {len(r.stderr)} characters long (not quoted and truncated)")
    if PY_WARNING.search(r.stderr):
        problems.append("a Python warning leaked to stderr")
    msg = r.stderr.strip()
    for s in call.msg_contains:             # a tuple entry: any of its alternatives
        alts = s if isinstance(s, tuple) else (s,)
        if not any(x in msg for x in alts):
            problems.append(f"the message does not name {' or '.join(map(repr, alts))}")
    for s in call.msg_excludes:
        if s in msg:
            problems.append(f"the message contains {s!r} (a temporary file instead of the user's path)")
    return problems


def _report(c: Case, r: Result, problems: list[str]) -> None:
    """With $MINEFINDER_HOSTILE_REPORT set, append one JSON line per case (for the diagnosis)."""
    path = os.environ.get("MINEFINDER_HOSTILE_REPORT")
    if not path:
        return
    lines = r.stderr.strip().splitlines()
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(json.dumps({"id": f"{c.cls}-{c.name}", "cls": c.cls, "ok": not problems, "problems": problems,
                             "rc": r.rc, "timed_out": r.timed_out, "last_stderr": lines[-1][:400] if lines else "",
                             "seconds": round(r.seconds, 2), "maxrss_mib": r.maxrss >> 20,
                             "args": [_short(a) for a in r.args]}) + "\n")


def check_case(c: Case, tmp_path: Path, assets, request) -> None:
    """Set up case ``c`` in ``tmp_path/work``, run its command line and assert what the module docstring says
    (``assets``: the session's shared inputs; ``request``: for the extra fixtures the case ``needs``)."""
    fx = {name: request.getfixturevalue(name) for name in c.needs}
    d = tmp_path / "work"
    d.mkdir()
    call = c.setup(d, assets, fx)
    before = tree(d)
    stop = threading.Event()
    drains = [threading.Thread(target=_drain, args=(d / p, stop), daemon=True) for p in call.drain]
    for th in drains:
        th.start()
    try:
        r = run_cli(call.args, d, timeout=call.timeout) if c.subprocess else run_inproc(call.args, d)
    finally:
        stop.set()
        for th in drains:
            th.join(timeout=5)
    after = tree(d)
    problems = []
    if r.timed_out:
        problems.append(f"no answer within {call.timeout:g} s (hangs or runs unbounded)")
    elif r.rc == 2:
        if call.expect == "ok":
            problems.append("exit 2, expected success")
        problems += _one_line_error(r, call)
        problems += tree_diff(before, after)
        if r.maxrss > call.rss_limit:
            problems.append(f"refusal needed {r.maxrss / 2**30:.2f} GiB (peak RSS) before refusing")
    elif r.rc == 0:
        if call.expect == "error":
            problems.append("exit 0, expected a one-line error (exit 2)")
        if "Traceback" in r.stderr:
            problems.append("a traceback on stderr")
        if PY_WARNING.search(r.stderr):
            problems.append("a Python warning leaked to stderr")
        problems += tree_diff(before, after, allowed=call.allow)
        if call.expect == "error_or_warning":
            try:
                warnings = json.loads(r.stdout, parse_constant=strict_constant).get("warnings")
            except ValueError as exc:
                warnings = None
                problems.append(f"stdout is not strict JSON ({exc})")
            if not warnings:
                problems.append("exit 0 with a confident answer: no 'warnings' in estimate --json")
        if call.check_ok is not None and not problems:
            try:
                call.check_ok(d, r)
            except AssertionError as exc:
                problems.append(f"wrong result: {exc}")
            except ValueError as exc:
                problems.append(f"unreadable result: {exc}")
    else:
        problems.append(f"exit code {r.rc}")
        problems += [p for p in _one_line_error(r, call) if p == "a traceback"]
        problems += tree_diff(before, after)
    _report(c, r, problems)
    assert not problems, f"{c.cls} {c.name}: " + "; ".join(problems) + "\n" + r.describe()
