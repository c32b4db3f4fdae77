"""Files per second of python -m skelpm.batch on a LocalCluster of 1 and 2 worker processes against
pmbuild -i folder/ --threads 2, and what the Dask scheduler adds per file (docs/python.md).

    .tools/venv/bin/python bench/python_batch.py [--files 40] [--model assets/hand.glb] [--repeat 3]
        [--pmbuild build-release/pm/tools/pmbuild] [--json out/python_batch.json]

pmbuild is built as the wheel is (Release: -O3 -DNDEBUG), e.g.
    cmake -S . -B build-release -G Ninja -DCMAKE_BUILD_TYPE=Release -DPM_BUILD_TESTS=OFF -DPM_BUILD_BENCH=OFF \
        -DPM_BUILD_VIEWER=OFF && cmake --build build-release --target pmbuild

Every run rebuilds every file (--force); the median of --repeat runs is reported. The cluster is
started before the clock starts (its start-up is reported on its own). Scheduler overhead: the wall
time of N no-op tasks submitted the same way on one worker, per task, and the batch's wall time x
workers minus the builds' own time (as the workers measured it), per file.
"""
import argparse
import io
import json
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import skelpm
import skelpm.batch

ROOT = pathlib.Path(__file__).resolve().parents[1]


def noop(input, output, options):
    return {"status": 0, "messages": "", "builder": "", "seconds": 0.0}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--files", type=int, default=40)
    ap.add_argument("--model", default=str(ROOT / "assets/hand.glb"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--pmbuild", default=str(ROOT / "build-release/pm/tools/pmbuild"),
                    help="a Release pmbuild, as the wheel is built (build-test's keeps its asserts)")
    ap.add_argument("--json")
    a = ap.parse_args()
    from distributed import Client, LocalCluster, wait

    work = pathlib.Path(tempfile.mkdtemp(prefix="skelpm-bench-"))
    src = work / "in"
    src.mkdir()
    for i in range(a.files):
        shutil.copy(a.model, src / f"m{i:03d}.glb")
    results = {"files": a.files, "model": os.path.relpath(a.model, ROOT), "repeat": a.repeat, "cpus": os.cpu_count(),
               "load_average_before": os.getloadavg()}

    times = []
    for _ in range(a.repeat):
        t = time.perf_counter()
        subprocess.run([a.pmbuild, "-i", str(src), "-o", str(work / "pmbuild"), "--threads", "2", "--force", "-q"],
                       check=True)
        times.append(time.perf_counter() - t)
    results["pmbuild --threads 2"] = {"seconds": statistics.median(times), "files_per_s": a.files / statistics.median(times)}

    for workers in (1, 2):
        t = time.perf_counter()
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=40)
        client = Client(cluster)
        client.wait_for_workers(workers)
        startup = time.perf_counter() - t
        times, build_seconds = [], []
        for _ in range(a.repeat):
            t = time.perf_counter()
            status = skelpm.batch.run([str(src)], str(work / f"dask{workers}"), client, force=True, quiet=True,
                                      stdout=io.StringIO(), stderr=sys.stderr)
            times.append(time.perf_counter() - t)
            assert status == 0
        # The builds' own time: one more pass straight through build_task on the workers.
        futures = [client.submit(skelpm.batch.build_task, str(p), str(work / f"dask{workers}" / p.name),
                                 skelpm._build_args(None, None, None, 1, None, "joint", "sum", "optimal", 4096),
                                 pure=False) for p in sorted(src.iterdir())]
        t = time.perf_counter()
        build_seconds = sum(f["seconds"] for f in client.gather(futures))
        gather_wall = time.perf_counter() - t
        wall = statistics.median(times)
        entry = {"seconds": wall, "files_per_s": a.files / wall, "cluster_startup_s": startup,
                 "build_seconds_sum": build_seconds,
                 "overhead_per_file_ms": 1000 * max(0.0, wall * workers - build_seconds) / a.files}
        if workers == 1:
            n = 200
            t = time.perf_counter()
            fs = [client.submit(noop, "x", "y", {}, pure=False) for _ in range(n)]
            wait(fs)
            entry["noop_task_ms"] = 1000 * (time.perf_counter() - t) / n
        results[f"dask {workers} worker(s)"] = entry
        client.close()
        cluster.close()
    results["load_average_after"] = os.getloadavg()
    shutil.rmtree(work, ignore_errors=True)
    text = json.dumps(results, indent=1)
    print(text)
    if a.json:
        pathlib.Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        pathlib.Path(a.json).write_text(text + "\n")


if __name__ == "__main__":
    main()
