"""python3 -m skelpm.batch: pmbuild's batch rules on a Dask LocalCluster (2 worker processes on
127.0.0.1): 40 files, a worker killed mid-batch, a second run skipping everything, a bad file
failing alone, and the same summary and manifest as pmbuild -i folder/."""
import io
import json
import os
import pathlib
import re
import shutil
import signal
import sys
import threading
import time

import pytest

import skelpm
import skelpm.batch
from conftest import HAND, ROBOT, TRUNCATED, run

distributed = pytest.importorskip("distributed", reason="python3-distributed (scripts/setup.sh installs it)")

pytestmark = pytest.mark.timeout(300)


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None, silence_logs=40)
    c = distributed.Client(cluster, timeout=60)
    c.wait_for_workers(2, timeout=60)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """40 inputs: 36 copies of the hand and 4 of the robot under different names."""
    d = tmp_path_factory.mktemp("batch") / "in"
    d.mkdir()
    for i in range(40):
        shutil.copy(ROBOT if i % 10 == 9 else HAND, d / f"model_{i:02d}.glb")
    return d


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The two containers pmbuild's batch makes (one thread per file; the same bytes for any count)."""
    d = tmp_path_factory.mktemp("ref")
    return {src: (skelpm.build(src, d / (src.stem + ".glb"), threads=1, report=False), (d / (src.stem + ".glb")).read_bytes())
            for src in (HAND, ROBOT)}


def batch(client, inputs, out, **kw):
    o, e = io.StringIO(), io.StringIO()
    status = skelpm.batch.run([str(i) for i in inputs], str(out), client, stdout=o, stderr=e, **kw)
    return status, o.getvalue(), e.getvalue()


def leftovers(out):
    return [p.name for p in pathlib.Path(out).iterdir() if ".tmp" in p.name]


def test_forty_files_one_worker_killed(client, folder, reference, tmp_path):
    out = tmp_path / "out"
    result = {}
    t = threading.Thread(target=lambda: result.update(zip(("status", "out", "err"), batch(client, [folder], out))))
    pids = client.run(os.getpid)  # worker address -> pid
    t.start()
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not out.is_dir() or len(list(out.glob("model_*.glb"))) < 6):
        time.sleep(0.02)
    victim_addr, victim = sorted(pids.items())[0]
    os.kill(victim, signal.SIGKILL)  # mid-batch: its running build is lost, the scheduler reruns it
    killed_at = len(list(out.glob("model_*.glb")))
    t.join(240)
    assert not t.is_alive(), "the batch did not finish"
    assert 6 <= killed_at < 40, killed_at
    assert result["status"] == 0, result["err"]
    assert result["out"] == "pmbuild: 40 file(s): 40 built, 0 up to date, 0 failed\n"
    # Nothing lost or partial: every output whole (the reference's bytes) and loadable; no temporary left.
    for i in range(40):
        path = out / f"model_{i:02d}.glb"
        src = ROBOT if i % 10 == 9 else HAND
        assert path.read_bytes() == reference[src][1], path
    assert skelpm.open(out / "model_00.glb").triangle_counts[-1] == 5520
    assert leftovers(out) == []
    manifest = json.loads((out / "pmbuild-manifest.json").read_text())
    assert sorted(manifest) == [f"model_{i:02d}.glb" for i in range(40)]
    assert {m["input"] for m in manifest.values()} == {str(folder / f"model_{i:02d}.glb") for i in range(40)}
    assert {m["builder"] for m in manifest.values()} == {skelpm.batch.builder()}
    # The nanny restarted the killed worker: a new process, and the cluster is whole again.
    client.wait_for_workers(2, timeout=60)
    assert victim not in client.run(os.getpid).values()

    # A second run: everything up to date, nothing built.
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    status, o, e = batch(client, [folder], out)
    assert (status, o, e) == (0, "pmbuild: 40 file(s): 0 built, 40 up to date, 0 failed\n", "")
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.name != "pmbuild-manifest.json"} == \
        {k: v for k, v in before.items() if k != "pmbuild-manifest.json"}

    # A bad file fails alone; the others stay up to date; its message is pmbuild's.
    bad = folder / "zz_bad.glb"
    shutil.copy(TRUNCATED, bad)
    try:
        status, o, e = batch(client, [folder], out)
    finally:
        bad.unlink()
    assert status == 1
    assert o == "pmbuild: 41 file(s): 0 built, 40 up to date, 1 failed\n"
    assert e == f"pmbuild: failed:\n  {bad}: GLB header says 3056 bytes, the file has 1528 (truncated?)\n"
    assert not (out / "zz_bad.glb").exists() and leftovers(out) == []


def test_same_rules_as_pmbuild(client, tmp_path, pmbuild):
    """pmbuild -i folder/ and skelpm.batch on the same folder: the same lines (but the builder's
    digest, which names each program) and the same manifest entries."""
    d = tmp_path / "in"
    d.mkdir()
    shutil.copy(HAND, d / "a.glb")
    shutil.copy(HAND, d / "b.gltf.glb")
    shutil.copy(TRUNCATED, d / "c.glb")
    (d / "notes.txt").write_text("not a model")
    os.mkfifo(d / "pipe.glb")  # not a regular file: skipped with a warning
    (d / "b.glb").symlink_to("/etc/hostname")  # leads out of the folder: skipped
    lines = {}
    for who in ("pmbuild", "python"):
        out = tmp_path / who
        if who == "pmbuild":
            p = run([pmbuild, "-i", d, "-o", out, "--lods", "0.5", "--frames", "4"])
            status, o, e = p.returncode, p.stdout, p.stderr
        else:
            args = skelpm.batch._parser().parse_args([str(d), str(out), "--local", "1", "--lods", "0.5", "--frames", "4"])
            status, o, e = batch(client, [d], out, options=skelpm.batch.options_of(args))
        manifest = json.loads((out / "pmbuild-manifest.json").read_text())
        lines[who] = (status, o, e.replace(str(out), "OUT"),
                      {k: (v["input"], v["options"]) for k, v in manifest.items()}, sorted(p.name for p in out.iterdir()))
    assert lines["python"] == lines["pmbuild"]
    status, o, e, manifest, files = lines["python"]
    assert status == 1 and o == "pmbuild: 3 file(s): 2 built, 0 up to date, 1 failed\n"
    assert "pipe.glb" in e and "b.glb" in e and "c.glb: GLB header says" in e
    assert sorted(manifest) == ["a.glb", "b.gltf.glb"]


def test_command_line(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    for name in ("one", "two", "three"):
        shutil.copy(HAND, d / f"{name}.glb")
    p = run([sys.executable, "-m", "skelpm.batch", d, tmp_path / "out", "--local", "2", "--ratio", "0.25"], timeout=240)
    assert p.returncode == 0, p.stderr
    assert p.stdout == "pmbuild: 3 file(s): 3 built, 0 up to date, 0 failed\n"
    for n in ("one", "two", "three"):
        assert skelpm.build is not None and (tmp_path / "out" / f"{n}.glb").stat().st_size > 0
    p = run([sys.executable, "-m", "skelpm.batch", d, tmp_path / "out", "--local", "1"], timeout=240)
    assert p.returncode == 0 and p.stdout == "pmbuild: 3 file(s): 3 built, 0 up to date, 0 failed\n"  # options changed
    p = run([sys.executable, "-m", "skelpm.batch", d, tmp_path / "out"], timeout=60)
    assert p.returncode == 2 and "--scheduler" in p.stderr


def test_temporaries_of_dead_workers_removed(tmp_path):
    out = tmp_path / "a.glb"
    out.write_bytes(b"whole")
    for name in ("a.glb.tmp-Ab12Cd", "a.glb.tmp-zzzzzz"):
        (tmp_path / name).write_bytes(b"part")
    (tmp_path / "a.glb.tmp-keep-me").write_bytes(b"not ours")  # not mkstemp's pattern
    (tmp_path / "b.glb.tmp-Ab12Cd").write_bytes(b"not a job's")
    assert skelpm.batch._remove_temporaries([str(out)]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.glb", "a.glb.tmp-keep-me", "b.glb.tmp-Ab12Cd"]


def test_sigterm_stops_and_records(tmp_path):
    """As pmbuild: SIGTERM starts no new file, records the finished ones, leaves no temporary."""
    import subprocess
    d = tmp_path / "in"
    d.mkdir()
    for i in range(30):
        shutil.copy(HAND, d / f"h{i:02d}.glb")
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "skelpm.batch", str(d), str(out), "--local", "2"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not out.is_dir() or len(list(out.glob("h*.glb"))) < 4):
        time.sleep(0.02)
    p.send_signal(signal.SIGTERM)
    o, e = p.communicate(timeout=120)
    assert p.returncode == 128 + signal.SIGTERM, e
    m = re.search(r"interrupted by SIGTERM: (\d+) of 30 file\(s\) not built", e)
    assert m and 0 < int(m.group(1)) < 30, e
    recorded = json.loads((out / "pmbuild-manifest.json").read_text())
    built = int(re.match(r"pmbuild: 30 file\(s\): (\d+) built", o).group(1))
    assert len(recorded) == built == 30 - int(m.group(1))
    for name in recorded:
        assert skelpm.open(out / name).triangle_counts[-1] == 5520
    assert leftovers(out) == []
    # The next run builds the rest and skips the recorded ones.
    p = run([sys.executable, "-m", "skelpm.batch", d, out, "--local", "2"], timeout=240)
    assert p.returncode == 0 and p.stdout == f"pmbuild: 30 file(s): {30 - built} built, {built} up to date, 0 failed\n"
