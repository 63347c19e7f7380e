"""scripts/contact_end_ablation.py: its end errors equal the acceptance test's, and with the
simulated hand and sensor switched off every contact end is found exactly."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))

import contact_end_ablation as ab  # noqa: E402


def test_end_errors_signed_per_true_run():
    truth = np.zeros(30, dtype=bool)
    truth[5:10] = truth[20:25] = True
    found = np.zeros(30, dtype=bool)
    found[6:8] = found[8:11] = True  # one run split in two: first start, last stop
    assert ab.end_errors(found, truth) == [1, 1, 30, 30]  # the second run is missed


def test_ideal_hand_gives_exact_ends_and_json(tmp_path, capsys):
    out = tmp_path / "table.json"
    assert ab.main(["--cases", "4", "--json", str(out)]) == 0
    table = json.loads(out.read_text())
    assert set(table) == set(ab.VARIANTS)
    ideal = table["none of the three"]
    assert ideal["ends"] > 0 and ideal["max"] <= 1 and ideal["within"] == ideal["ends"]
    assert "| simulator defaults |" in capsys.readouterr().out


def test_too_few_cases_is_a_usage_error():
    with pytest.raises(SystemExit) as exc:
        ab.main(["--cases", "3"])
    assert exc.value.code == 2


def test_end_errors_and_bar_are_the_acceptance_tests():
    import test_extraction_styles_acceptance as acc

    assert ab.WITHIN == acc.CONTACT_END_SAMPLES
    rng = np.random.default_rng(5)
    for _ in range(50):
        truth, found = rng.random(80) < 0.6, rng.random(80) < 0.6
        assert ab.end_errors(found, truth) == acc._contact_end_errors(found, truth)
