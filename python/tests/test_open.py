"""skelpm.open: a container's levels and the level's arrays."""
import pathlib

import numpy as np
import pytest

import skelpm
from conftest import HAND, ROBOT


def test_levels_and_arrays(hand_pm):
    pm = skelpm.open(hand_pm)
    assert pm.levels > 2000 and pm.level == pm.levels and pm.triangles == 5520
    assert pm.errors.dtype == np.float32 and pm.errors.shape == (pm.levels,)
    assert np.all(np.diff(pm.errors) <= 0) and pm.errors[0] > 0
    counts = pm.triangle_counts
    assert counts.shape == (pm.levels + 1,) and counts[-1] == 5520 and np.all(np.diff(counts) >= 0)
    assert pm.clips == ["clench", "curl", "spread"] or len(pm.clips) == 3
    (d,) = pm.domains
    assert d.skin == 0 and d.influence_sets >= 1
    n = len(pm.positions)
    assert pm.positions.shape == (n, 3) and pm.positions.dtype == np.float32
    assert pm.joints.shape == (n, 4 * d.influence_sets) and pm.joints.dtype == np.uint16
    assert pm.weights.shape == pm.joints.shape and np.allclose(pm.weights.sum(axis=1), 1, atol=1e-3)
    idx = pm.indices
    assert idx.shape == (5520, 3) and idx.dtype == np.uint32 and idx.max() < n


def test_views_without_copies(hand_pm):
    pm = skelpm.open(hand_pm)
    a, b = pm.positions, pm.positions
    assert np.shares_memory(a, b) and not a.flags.writeable and not a.flags.owndata
    assert np.shares_memory(pm.joints, pm.domains[0].joints)
    with pytest.raises(ValueError):
        a[0, 0] = 1.0
    idx = pm.indices
    assert np.shares_memory(idx, pm.indices)
    del pm  # the views keep the model alive
    assert np.isfinite(a).all() and idx.max() < len(a)


def test_set_level(hand_pm):
    pm = skelpm.open(hand_pm)
    pm.set_level(0)
    assert pm.level == 0 and pm.triangles == pm.triangle_counts[0] == len(pm.indices)
    quarter = pm.level_with_fraction(0.25)
    pm.set_level(quarter)
    assert len(pm.indices) == pm.triangle_counts[quarter] >= 0.25 * 5520
    assert pm.level_with_triangles(1000) <= pm.levels
    for bad in (-1, pm.levels + 1):
        with pytest.raises(IndexError):
            pm.set_level(bad)


def test_select_level(hand_pm):
    pm = skelpm.open(hand_pm)
    near = pm.select_level(0.5, tau_px=1.0, viewport=(1280, 720))
    far = pm.select_level(50.0, tau_px=1.0, viewport=720)
    assert 0 <= far < near <= pm.levels
    # The chosen level's omitted error projects under the budget, the one before it over.
    px = lambda level, d: (pm.errors[level] if level < pm.levels else 0.0) * 720 / (2 * d * np.tan(np.pi / 8))
    for d in (1e-3, 0.5, 5.0):
        level = pm.select_level(d)
        assert px(level, d) <= 1.0 and (level == 0 or px(level - 1, d) > 1.0)
    assert pm.select_level(1e9) == 0
    # Hysteresis: the level shown now is kept inside its band.
    assert pm.select_level(5.0, current=pm.select_level(5.0)) == pm.select_level(5.0)
    with pytest.raises(ValueError):
        pm.select_level(1.0, tau_px=0)


def test_many_domains(tmp_path):
    out = tmp_path / "robot.pm.glb"
    skelpm.build(ROBOT, out, report=False)
    pm = skelpm.open(out)
    assert len(pm.domains) > 1
    pm.set_level(pm.level_with_fraction(0.5))
    assert len(pm.indices) == pm.triangles == sum(d.triangles for d in pm.domains)
    assert pm.indices.max() < len(pm.positions) == sum(len(d.positions) for d in pm.domains)
    assert len(pm.joints) == len(pm.positions)
    for d in pm.domains:
        got = sum(len(d.primitive_indices(p)) for p in range(len(d.primitives)))
        assert got == d.triangles == len(d.indices)


def test_open_errors(tmp_path):
    with pytest.raises(skelpm.Error, match="not a progressive-mesh container"):
        skelpm.open(HAND)
    with pytest.raises(skelpm.Error):
        skelpm.open(tmp_path / "missing.glb")


def test_streamable_opens_as_the_container(tmp_path, hand_pm):
    """build(streamable=True) writes format 3.0; open() gives the same levels and arrays."""
    out = tmp_path / "hand.stream.glb"
    skelpm.build(HAND, out, streamable=True, report=False)
    assert out.stat().st_size < pathlib.Path(hand_pm).stat().st_size
    a, b = skelpm.open(hand_pm), skelpm.open(out)
    assert a.levels == b.levels and np.array_equal(a.errors, b.errors)
    for level in (0, a.levels // 3, a.levels):
        a.set_level(level)
        b.set_level(level)
        assert np.array_equal(a.indices, b.indices) and np.array_equal(a.positions, b.positions)
