"""The Blender example add-on (examples/blender/skelpm_lod.py), run headless in Debian's Blender.

Not skipped when Blender is missing: scripts/setup.sh installs it, and a missing one fails here."""
import json
import os
import pathlib
import shutil

import pytest

import skelpm
from conftest import HAND, ROOT, run


def test_blender_builds_and_imports_lods(tmp_path):
    blender = shutil.which("blender")
    if blender is None:
        pytest.fail("blender is not installed (Debian's package 'blender'; scripts/setup.sh installs it)")
    out, summary = tmp_path / "blender", tmp_path / "summary.json"
    env = dict(os.environ, SKELPM_PYTHONPATH=str(pathlib.Path(skelpm.__file__).parent.parent))
    p = run([blender, "-b", "--factory-startup", "--python", ROOT / "examples/blender/skelpm_lod.py", "--",
             "--import", HAND, "--ratios", "0.5,0.25", "--out", out, "--summary", summary],
            env=env, timeout=300)
    assert p.returncode == 0 and summary.is_file(), p.stdout[-3000:] + p.stderr[-3000:]
    s = json.loads(summary.read_text())
    assert s["status"] == ["FINISHED"]
    (original,) = s["originals"].values()
    assert original == 5520
    lods = sorted(s["lods"], key=lambda o: -o["triangles"])
    assert [o["name"] for o in lods] == ["Hand_LOD1", "Hand_LOD2"]
    assert [o["ratio"] for o in lods] == [0.5, 0.25]
    for o, r in zip(lods, (0.5, 0.25)):
        assert r * original <= o["triangles"] < (r + 0.05) * original, o
        assert o["parent"] == s["armature"] and o["armature_modifier"] == [s["armature"]]
        assert o["vertex_groups"] > 0 and o["collection"] == [f"{s['armature']} LODs"]
    # The imported armature copies are gone: one armature in the scene.
    assert sum(1 for n in s["objects"] if n.startswith(s["armature"])) == 1, s["objects"]
    assert s["files"] == ["HandRoot.glb", "HandRoot.pm.glb", "HandRoot_LOD1.glb", "HandRoot_LOD2.glb", "lods.blend"]
    pm = skelpm.open(out / f"{s['armature']}.pm.glb")
    assert pm.triangle_counts[-1] == original
