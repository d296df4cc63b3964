"""`ara-sim bench link --quick --json` reports its figures with their limits beside them."""

from __future__ import annotations

import json

import pytest

from ara_sim.cli import main


@pytest.mark.slow
def test_link_bench_quick(capsys):
    assert main(["bench", "link", "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["roundtrip_ms_median"] > 0 and out["roundtrip_limit_ms"] == 5.0
    assert out["frames_per_s"] > 0 and out["frames_per_s_needed"] == 50.0
    assert out["fuzz_examples_python"] == out["fuzz_examples_cpp"] == 2000
    assert out["fuzz_frames_accepted"] > 0
