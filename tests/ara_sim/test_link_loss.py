"""The `link-loss` scenario through the command line: the figures issue 6 asks for."""

from __future__ import annotations

import json

import pytest

from ara_sim.cli import main
from ara_sim.scenarios import RESULT_KEYS


@pytest.mark.slow
def test_link_loss_scenario_json(capsys):
    assert main(["run", "link-loss", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(RESULT_KEYS) <= set(out), set(RESULT_KEYS) - set(out)
    assert out["success"] is True
    assert out["falls"] == 0 and out["safety_violations"] == 0
    assert 0.0 < out["watchdog_stop_ms"] <= 100.0
    assert out["link_loss_detect_ms"] <= 200.0
    assert out["reconnects"] == 1
    assert out["bad_frames"] >= 0 and abs(out["distance_m"] - 0.5) <= 0.02
