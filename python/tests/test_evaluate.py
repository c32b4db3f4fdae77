"""skelpm.evaluate: pmeval's figures as a dict."""
import json

import pytest

import skelpm
from conftest import HAND, run


def test_same_figures_as_pmeval(tmp_path, hand_pm, pmeval):
    figures = skelpm.evaluate(HAND, hand_pm, ratios=[1.0, 0.25], frames=2, samples=2000)
    out = tmp_path / "cli.json"
    p = run([pmeval, HAND, hand_pm, "--ratios", "1,0.25", "--frames", "2", "--samples", "2000", "--json", out, "-q"])
    assert p.returncode == 0, p.stderr
    assert figures == json.loads(out.read_text())
    assert figures["container"] is True and len(figures["levels"]) == 2
    fine, quarter = figures["levels"]
    assert fine["frames"]["mean"]["rms"] < quarter["frames"]["mean"]["rms"]
    assert quarter["bind"]["hausdorff"] > 0


def test_errors_carry_pmeval_message(tmp_path, hand_pm, pmeval):
    p = run([pmeval, HAND, hand_pm, "--levels", "99999999", "--samples", "100"])
    assert p.returncode == 1
    with pytest.raises(skelpm.Error) as e:
        skelpm.evaluate(HAND, hand_pm, levels=[99999999], samples=100)
    assert "pmeval: " + str(e.value) == p.stderr.strip()
    with pytest.raises(ValueError):
        skelpm.evaluate(HAND, hand_pm, levels=[0], ratios=[0.5])
