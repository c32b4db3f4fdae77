"""Shared fixtures: the repository's assets and the C++ tools the Python side is compared against."""
import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
ASSETS = ROOT / "assets"
HAND = ASSETS / "hand.glb"
ROBOT = ASSETS / "robot.glb"
TRUNCATED = ROOT / "tests" / "data" / "bad" / "gltf_truncated.glb"


def tool(name: str) -> pathlib.Path:
    """pmbuild or pmeval from the C++ build (scripts/test.sh builds build-test/ before pytest runs);
    SKELPM_BUILD_DIR names another build folder. Missing is a failure, not a skip."""
    build = pathlib.Path(os.environ.get("SKELPM_BUILD_DIR", ROOT / "build-test"))
    path = build / ("pm/tools" if name == "pmbuild" else "eval") / name
    if not path.is_file():
        pytest.fail(f"missing {path}: build it first (cmake --build {build} --target {name}) or set SKELPM_BUILD_DIR")
    return path


@pytest.fixture(scope="session")
def pmbuild() -> pathlib.Path:
    return tool("pmbuild")


@pytest.fixture(scope="session")
def pmeval() -> pathlib.Path:
    return tool("pmeval")


@pytest.fixture(scope="session")
def hand_pm(tmp_path_factory) -> pathlib.Path:
    """assets/hand.glb built once into a container."""
    import skelpm
    out = tmp_path_factory.mktemp("hand") / "hand.pm.glb"
    skelpm.build(HAND, out, report=False)
    return out


def run(cmd, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
