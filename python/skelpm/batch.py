"""pmbuild's batch mode on a Dask cluster: every file one task.

    python3 -m skelpm.batch IN_DIR OUT_DIR --scheduler tcp://HOST:PORT [pmbuild's options]
    python3 -m skelpm.batch IN_DIR OUT_DIR --local 4                  # a LocalCluster of 4 processes

The rules are pmbuild's own, run from its C++ (pm/tools/batch.cpp through skelpm._skelpm): which
files (every .glb/.gltf directly in IN_DIR, symlinks leading out and non-regular entries skipped
with a warning, --list files), their output names (OUT_DIR/<stem>.glb, two inputs with one name
fail), the skip rule (the output is newer than its input and OUT_DIR/pmbuild-manifest.json says it
was built from that input with the same options and builder), the manifest, each file's warnings,
the summary line and the failure list. This module only moves the builds onto the cluster:

- The client plans (reads the manifest), submits one task per file to build, and records each
  result as it arrives; only the client writes the manifest.
- A worker builds its file with pmbuild's build_file() straight into OUT_DIR, which must be a
  folder every worker and the client see at the same path (a shared file system: NFS, SMB, a
  cluster file system). The output is written to a temporary file beside it and renamed into
  place, so a reader sees the old file or the whole new one, never part of one. Inputs and
  outputs are made absolute paths on the client, so workers need the same mount point.
- A worker that dies (killed, out of memory, its machine lost) has its task rescheduled by the
  Dask scheduler on another worker (up to distributed.scheduler.allowed-failures times, 3 by
  default; then the file fails with "a worker died building it"). Temporary files such a worker
  left beside an output are removed at the end. A file that fails to build fails alone.
- The manifest records the builder of each file as the worker reported it (pmbuild's version,
  the container format and a digest of the worker's skelpm module), so a cluster upgraded to
  another build rebuilds everything, as a new pmbuild does.

Exit status: 0, or 1 when any file failed (as pmbuild); 128 + the signal after SIGINT (Ctrl-C),
SIGTERM or SIGHUP: no file starts after it, the finished ones are recorded, a file a worker is
still writing lands whole (atomic rename) and is rebuilt by the next run.
"""
from __future__ import annotations

import argparse
import glob
import os
import re
import signal
import socket
import sys
import time
from typing import Any, Dict, List, Optional, Sequence, TextIO

from . import _build_args, _skelpm

__all__ = ["run", "build_task", "main", "builder"]


def builder() -> str:
    """The builder this process's skelpm records in the manifest."""
    return _skelpm.builder_text(_skelpm.file_digest(_skelpm.__file__))


def build_task(input: str, output: str, options: Dict[str, Any]) -> Dict[str, Any]:
    """One file, on a worker: pmbuild's batch build of it. Returns its status, its messages (the
    warnings of a built file, the errors of a failed one, as pmbuild prints them), the worker's
    builder, host and pid, and the build's wall time."""
    start = time.perf_counter()
    status, messages = _skelpm.batch_build(input, output, options)
    return {"status": status, "messages": messages, "builder": builder(), "host": socket.gethostname(),
            "pid": os.getpid(), "seconds": time.perf_counter() - start}


class Interrupted(BaseException):  # as KeyboardInterrupt: no "except Exception" takes it
    """Raised in the client by SIGINT, SIGTERM or SIGHUP while a batch runs (see :func:`main`)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


# main()'s signal handlers raise Interrupted only while run() waits for the builds; at any other
# moment (planning, recording the manifest) the signal is kept and acted on at the next wait.
_signals = {"armed": False, "pending": 0}


def _on_signal(signum, frame):
    if _signals["armed"]:
        _signals["armed"] = False
        raise Interrupted(signum)
    _signals["pending"] = _signals["pending"] or signum


_TEMPORARY = re.compile(r"\.tmp-[A-Za-z0-9]{6}$")  # mkstemp's suffix, as the container writer makes it


def _remove_temporaries(outputs: Sequence[str]) -> int:
    """Removes what a dead worker left beside its output (OUTPUT.tmp-XXXXXX); how many."""
    removed = 0
    for out in outputs:
        for path in glob.glob(glob.escape(out) + ".tmp-*"):
            if _TEMPORARY.search(path) and os.path.isfile(path) and not os.path.islink(path):
                try:
                    os.unlink(path)
                    removed += 1
                except OSError:
                    pass
    return removed


class _Bar:
    def __init__(self, stream: TextIO, enabled: bool):
        self.stream, self.enabled = stream, enabled

    def draw(self, done: int, total: int, failed: int) -> None:
        if self.enabled:
            self.stream.write("\r" + _skelpm.progress_text(done, total, failed))
            self.stream.flush()

    def clear(self) -> None:
        if self.enabled:
            self.stream.write("\r\033[K")
            self.stream.flush()


def run(inputs: Sequence[str], out_dir: str, client: Any, options: Optional[Dict[str, Any]] = None,
        lists: Sequence[str] = (), force: bool = False, quiet: bool = False, progress: Optional[bool] = None,
        stdout: TextIO = None, stderr: TextIO = None) -> int:
    """Builds every input (files or folders, as pmbuild -i) into ``out_dir`` on ``client``'s cluster.

    ``options`` are pmbuild's (the dict skelpm's build options make: see :func:`main`'s flags);
    ``client`` a ``distributed.Client``. Prints what ``pmbuild -i`` prints (warnings, the summary,
    the failures) on ``stdout``/``stderr`` and returns its exit status. ``progress``: draw the bar
    (default: when ``stderr`` is a terminal and not ``quiet``).
    """
    from distributed import as_completed

    stdout = stdout or sys.stdout
    stderr = stderr or sys.stderr
    options = dict(options or _build_args(None, None, None, 1, None, "joint", "sum", "optimal", 4096))
    inputs = [os.path.abspath(i) for i in inputs]
    lists = [os.path.abspath(i) for i in lists]
    out_dir = os.path.abspath(out_dir)
    try:
        jobs, skipped = _skelpm.batch_jobs(inputs, lists, out_dir)
    except _skelpm.Error as e:
        stderr.write(f"pmbuild: {e}\n")
        return 1
    if not quiet:
        for line in skipped:
            stderr.write(line + "\n")
    try:
        plan = _skelpm.BatchRun(jobs, out_dir, _skelpm.batch_signature(options), builder(), force, quiet)
    except _skelpm.Error as e:
        stderr.write(f"pmbuild: {e}\n")
        return 1
    stderr.write(plan.planned)
    todo = list(plan.todo)
    total = plan.size
    failed = sum(plan.outcome(i) == "failed" for i in range(total))
    done = total - len(todo)
    bar = _Bar(stderr, (not quiet) and (progress if progress is not None else stderr.isatty()))
    bar.draw(done, total, failed)

    futures = {}
    for i in todo:
        inp, out = plan.job(i)
        # One key per output and run: a resubmitted batch never reuses another run's result.
        key = f"pmbuild-{os.path.basename(out)}-{os.getpid()}-{time.time_ns()}-{i}"
        futures[client.submit(build_task, inp, out, options, key=key, pure=False)] = i
    interrupted = 0
    try:
        _signals["armed"] = True
        if _signals["pending"]:
            raise Interrupted(_signals["pending"])
        for future in as_completed(list(futures)):
            i = futures[future]
            inp, _ = plan.job(i)
            try:
                r = future.result()
                built, messages, by = r["status"] == 0, r["messages"], r["builder"]
            except Exception as e:  # the task itself failed: every try died with its worker, or worse
                name = type(e).__name__
                why = "a worker died building it each time it ran" if name == "KilledWorker" else f"{name}: {e}"
                built, messages, by = False, f"pmbuild: {inp}: {why}\n", ""
            plan.record(i, built, messages, by)
            done += 1
            failed += not built
            if built and messages:  # its warnings, together, above the bar
                bar.clear()
                stderr.write(messages if messages.endswith("\n") else messages + "\n")
            bar.draw(done, total, failed)
            # Let go of the result now: a future still held whose result lived on a worker that
            # dies later is computed again by the scheduler, and that build would rewrite its
            # output after the batch has recorded it (or after it has returned).
            del futures[future]
            del future
        _signals["armed"] = False
    except (KeyboardInterrupt, Interrupted) as e:
        _signals["armed"] = False
        interrupted = e.signum if isinstance(e, Interrupted) else signal.SIGINT
        client.cancel(list(futures))
    _signals["pending"] = 0
    bar.clear()
    _signals["outputs"] = [plan.job(i)[1] for i in todo]
    removed = _remove_temporaries(_signals["outputs"])
    if removed and not quiet:
        stderr.write(f"pmbuild: removed {removed} temporary file(s) left by workers that died\n")
    status, out, err = plan.finish()
    stdout.write(out)
    stdout.flush()
    stderr.write(err)
    if interrupted:
        not_built = sum(plan.outcome(i) == "not run" for i in range(total))
        stderr.write(f"pmbuild: interrupted by {signal.Signals(interrupted).name}: {not_built} of {total} file(s) not "
                     "built (the finished ones are recorded; run again to build the rest)\n")
        return 128 + int(interrupted)
    return status


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python3 -m skelpm.batch",
        description="pmbuild's batch mode on a Dask cluster: every .glb/.gltf in the inputs built into OUT_DIR, "
                    "one task per file, with pmbuild's manifest, skip rules, warnings and summary. OUT_DIR (and the "
                    "inputs) must be at the same path on every worker.")
    p.add_argument("paths", nargs="+", metavar="IN", help="input folders or files, then OUT_DIR")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="a running dask scheduler")
    where.add_argument("--local", type=int, metavar="N", help="a LocalCluster of N worker processes on this machine")
    p.add_argument("--list", action="append", default=[], help="a file naming one input per line")
    p.add_argument("--force", action="store_true", help="rebuild outputs that are up to date")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="draw the progress bar (default: on a terminal)")
    g = p.add_argument_group("pmbuild's options (pmbuild -h)")
    g.add_argument("--frames", type=int, default=8)
    g.add_argument("--extremes", choices=("all", "per-joint", "none"), default="all")
    g.add_argument("--extreme-deg", type=float, default=15.0)
    g.add_argument("--max-poses", type=int, default=256)
    g.add_argument("--no-bind", action="store_true")
    g.add_argument("--bind-only", action="store_true")
    g.add_argument("--placement", choices=("joint", "paper"), default="joint")
    g.add_argument("--combine", choices=("sum", "max"), default="sum")
    g.add_argument("--weights", choices=("optimal", "barycentric", "printed"), default="optimal")
    g.add_argument("--lods", help="also write MSFT_lod levels at these fractions, e.g. 0.5,0.25,0.1")
    g.add_argument("--streamable", action="store_true", help="the container laid out to stream (format 3.0)")
    size = g.add_mutually_exclusive_group()
    size.add_argument("--ratio", type=float)
    size.add_argument("--target-tris", type=int)
    g.add_argument("--memory-budget", type=int, default=4096, metavar="MB")
    g.add_argument("--threads", type=int, default=1,
                   help="threads per file's build (default 1: files side by side, as pmbuild's batch)")
    return p


def options_of(args: argparse.Namespace) -> Dict[str, Any]:
    """pmbuild's options from parsed flags, checked as skelpm.build checks them."""
    try:
        lods = [float(f) for f in args.lods.split(",")] if args.lods else None
    except ValueError:
        raise ValueError(f"--lods wants fractions in (0, 1) separated by commas, got '{args.lods}'")
    poses = dict(frames=args.frames, extremes=args.extremes, extreme_deg=args.extreme_deg,
                 max_poses=args.max_poses, bind=not args.no_bind, bind_only=args.bind_only)
    return _build_args(args.ratio, lods, poses, args.threads, args.target_tris, args.placement, args.combine,
                       args.weights, args.memory_budget, args.streamable)


def main(argv: Optional[List[str]] = None) -> int:
    args = _parser().parse_args(argv)
    if len(args.paths) < 2 and not args.list:
        _parser().error("wants IN_DIR (or files) and OUT_DIR")
    *inputs, out_dir = args.paths
    try:
        options = options_of(args)
    except ValueError as e:
        sys.stderr.write(f"pmbuild: {e}\n")
        return 1
    from distributed import Client, LocalCluster

    # As pmbuild: SIGINT, SIGTERM and SIGHUP (those not ignored) stop the batch; what finished is recorded.
    for s in (signal.SIGTERM, signal.SIGHUP, signal.SIGINT):
        if signal.getsignal(s) is not signal.SIG_IGN:
            signal.signal(s, _on_signal)
    if args.local is not None:
        if args.local < 1:
            _parser().error("--local wants N >= 1")
        cluster = LocalCluster(n_workers=args.local, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None)
        client = Client(cluster)
    else:
        cluster, client = None, Client(args.scheduler)
    try:
        return run(inputs, out_dir, client, options, lists=args.list, force=args.force, quiet=args.quiet,
                   progress=args.progress)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
            # A worker stopped with the cluster (after an interrupt) may have left a temporary.
            _remove_temporaries(_signals.get("outputs", []))


if __name__ == "__main__":
    sys.exit(main())
