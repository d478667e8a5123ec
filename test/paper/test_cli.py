import json
from pathlib import Path

import pytest

from fracpd_ros.paper.cli import main

STEP_METRICS = {"settling_energy", "settling_time", "rise_time", "overshoot_pct"}


def test_json_follows_the_documented_schema(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "tables.json"
    assert main(["--json", str(out)]) == 0
    text = capsys.readouterr().out
    for title in ("Table 1", "Table 2", "Table 3", "Table 4"):
        assert title in text
    data = json.loads(out.read_text())
    assert set(data) == {"table1", "table2", "table3", "table4"}
    assert set(data["table1"]) == {"a1", "b1", "c1", "d1", "e1"}
    assert set(data["table1"]["a1"]) == {"mu", "phi"} | STEP_METRICS
    assert set(data["table2"]) == {"a2", "b2", "c2", "d2", "e2"}
    assert set(data["table2"]["e2"]) == {"zeta", "psi"} | STEP_METRICS
    assert set(data["table3"]) == {"omega_n", "pd", "pdd_half", "pd_mu"}
    assert set(data["table3"]["pd"]) == {"Kp", "Kd"}
    assert set(data["table3"]["pdd_half"]) == {"Kp", "Kd", "Khd"}
    assert set(data["table3"]["pd_mu"]) == {"Kp", "Kfd", "mu"}
    assert set(data["table4"]) == {"CTS", "DTS"}
    for model in ("CTS", "DTS"):
        assert set(data["table4"][model]) == {"pd", "pd_mu", "pdd_half"}
        assert set(data["table4"][model]["pd"]) == {"e_max", "e_mean", "m_max", "e_s"}
    assert data["table2"]["e2"]["zeta"] == 1.09


def test_plots_are_written(tmp_path: Path) -> None:
    assert main(["--plots", str(tmp_path / "figs")]) == 0
    names = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert names == [
        "fig09_step_pd_mu.png",
        "fig10_step_pdd_half.png",
        "fig11_trapezoid_tad5.png",
        "fig12_trapezoid_tad10.png",
        "fig13_trapezoid_tad20.png",
        "fig16_cts.png",
        "fig17_dts.png",
    ]
    assert all((tmp_path / "figs" / n).stat().st_size > 10_000 for n in names)


def test_unwritable_targets_are_clear_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["--plots", str(blocker)]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err
    assert main(["--json", str(tmp_path / "missing" / "t.json")]) == 2
    assert "no directory" in capsys.readouterr().err
