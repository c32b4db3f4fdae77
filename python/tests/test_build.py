"""skelpm.build: pmbuild's build of one file, its summary as data, its errors as skelpm.Error."""
import json
import os
import threading
import time

import pytest

import skelpm
from conftest import HAND, ROBOT, TRUNCATED, run


def test_container_summary(tmp_path):
    out = tmp_path / "hand.pm.glb"
    r = skelpm.build(HAND, out)
    assert out.is_file() and r.output == str(out) and r.input == str(HAND)
    assert r.triangles_in == 5520 and r.triangles_out == 5520 and 0 < r.triangles_coarsest < 100
    assert r.domains == 1 and r.levels > 2000 and r.poses == 32
    assert r.pose_text.startswith("32 poses (bind + 8 frames x 3 clips")
    assert r.warnings == []
    assert set(r.timings) == {"load_ms", "build_ms", "write_ms", "total_ms"}
    assert r.timings["total_ms"] >= r.timings["build_ms"] > 0
    # The --report document, as plain data.
    assert r.report["output"] == str(out) and len(r.report["domains"]) == 1
    assert r.report["model_levels"][-1]["triangles"] == 5520
    json.dumps(r.to_dict())  # plain data all the way down
    assert r.line.startswith(f"{HAND} -> {out}: 5520 -> 5520 triangles")


def test_same_bytes_and_line_as_pmbuild(tmp_path, pmbuild):
    ours, theirs = tmp_path / "py.glb", tmp_path / "cli.glb"
    r = skelpm.build(HAND, ours, ratio=0.25, threads=2, report=False)
    p = run([pmbuild, "-i", HAND, "-o", theirs, "--ratio", "0.25", "--threads", "2"])
    assert p.returncode == 0, p.stderr
    assert ours.read_bytes() == theirs.read_bytes()
    assert r.report is None and r.triangles_out < r.triangles_in
    # pmbuild's line but for the output's name and the milliseconds.
    line = p.stdout.strip()[len("pmbuild: "):]
    strip = lambda s: s.rsplit(",", 1)[0].split(": ", 1)[1]
    assert strip(line) == strip(r.line)


def test_options_reach_the_builder(tmp_path):
    r = skelpm.build(HAND, tmp_path / "a.glb", poses="bind-only", report=False)
    assert r.poses == 1
    r = skelpm.build(HAND, tmp_path / "b.glb", poses={"frames": 2, "extremes": "none"}, report=False)
    assert r.poses == 1 + 2 * 3 + 1  # bind, 2 frames x 3 clips, the morph target
    r = skelpm.build(HAND, tmp_path / "c.glb", poses=skelpm.Poses(max_poses=5), report=False)
    assert r.poses == 5 and "capped by --max-poses 5" in r.pose_text
    r = skelpm.build(HAND, tmp_path / "d.glb", target_tris=1000, report=False)
    assert 1000 <= r.triangles_out < 1010
    r = skelpm.build(ROBOT, tmp_path / "e.glb", lods=[0.5, 0.1], report=tmp_path / "e.json")
    assert r.domains > 1 and json.loads((tmp_path / "e.json").read_text()) == r.report


def test_bad_arguments_raise_before_building(tmp_path):
    for kw in ({"ratio": 0}, {"ratio": 1.5}, {"lods": [1.0]}, {"poses": "some"}, {"poses": {"frame": 2}},
               {"placement": "best"}, {"threads": -1}, {"ratio": 0.5, "target_tris": 10}):
        with pytest.raises((ValueError, TypeError)):
            skelpm.build(HAND, tmp_path / "x.glb", **kw)
    assert not (tmp_path / "x.glb").exists()


@pytest.mark.parametrize("case", ["missing", "truncated", "folder", "report_is_output"])
def test_errors_carry_pmbuild_message(tmp_path, pmbuild, case):
    inp, out, extra, kw = str(TRUNCATED), str(tmp_path / "o.glb"), [], {}
    if case == "missing":
        inp = str(tmp_path / "nothing.glb")
    elif case == "folder":
        inp, out = str(HAND), str(tmp_path)
    elif case == "report_is_output":
        inp, extra, kw = str(HAND), ["--report", out], {"report": out}
    p = run([pmbuild, "-i", inp, "-o", out, *extra])
    assert p.returncode == 1
    with pytest.raises(skelpm.Error) as e:
        skelpm.build(inp, out, **kw)
    assert "pmbuild: " + str(e.value) == p.stderr.strip()
    if case != "folder":
        assert not os.path.exists(out)
    assert not [f for f in os.listdir(tmp_path) if ".tmp" in f]


def test_gil_released_while_building(tmp_path):
    """The main thread keeps running Python while another thread builds."""
    done, ticks = threading.Event(), 0
    failure = []

    def work():
        try:
            skelpm.build(ROBOT, tmp_path / "robot.glb", threads=1, report=False)
        except Exception as e:  # pragma: no cover
            failure.append(e)
        finally:
            done.set()

    t = threading.Thread(target=work)
    start = time.perf_counter()
    t.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0)
    t.join()
    elapsed = time.perf_counter() - start
    assert not failure
    # Thousands of iterations per second of build; with the GIL held there would be a handful.
    assert ticks > 1000 * elapsed, (ticks, elapsed)


def test_threads_build_side_by_side(tmp_path):
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda i: skelpm.build(HAND, tmp_path / f"h{i}.glb", threads=1, report=False), range(4)))
    blobs = {(tmp_path / f"h{i}.glb").read_bytes() for i in range(4)}
    assert len(blobs) == 1 and all(r.levels == results[0].levels for r in results)
