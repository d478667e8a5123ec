import io
import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from fracpd_ros.core import Tuning
from fracpd_ros.tuning import StepMap
from fracpd_ros.tuning._cli import ProgressBar
from fracpd_ros.tuning.bode_cli import main as bode_main
from fracpd_ros.tuning.maps_cli import main as maps_main
from fracpd_ros.tuning.tune_cli import main as tune_main

COARSE = ["--mu-step", "0.25", "--phi-step", "1", "--zeta-step", "0.25", "--psi-step", "1"]


def test_tune_example_prints_one_json_object_with_the_node_names(
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = "--law pdd_half --psi 2 --overshoot 13.5 --kp 0.25 --inertia 1.04e-3 --json"
    assert tune_main(argv.split()) == 0
    record = json.loads(capsys.readouterr().out)
    for name in ("zeta", "psi", "phi", "mu", "kp", "kd", "khd", "kfd", "inertia"):
        assert isinstance(record[name], float)
    assert record["law"] == "pdd_half"
    assert record["psi"] == 2.0
    assert record["zeta"] == pytest.approx(1.1096, abs=1e-3)
    assert record["overshoot_pct"] == pytest.approx(13.5, abs=1e-4)
    gains = Tuning.pdd_half(record["zeta"], 2.0).gains(0.25, 1.04e-3)
    assert record["kd"] == pytest.approx(gains.kd)
    assert record["khd"] == pytest.approx(gains.khd)
    assert record["kfd"] == 0.0


def test_tune_writes_the_params_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "pd_mu.yaml"
    argv = ["--law", "pd_mu", "--mu", "0.8", "--as-pd-zeta", "1", "--kp", "0.25"]
    assert tune_main([*argv, "--inertia", "1.04e-3", "--yaml", str(path)]) == 0
    assert "phi = 3.832" in capsys.readouterr().out
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[:4] == [
        "fracpd_controller:",
        "  ros__parameters:",
        "    law: pd_mu",
        "    kp: 0.25",
    ]
    assert [line.split(":")[0].strip() for line in lines[4:]] == ["kfd", "mu", "inertia"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        ("--law pd_mu --mu 0.8 --overshoot 0", "overshoot=0.0 %: must be in (0, 100)"),
        ("--law pd_mu --mu 0.8 --overshoot 120", "must be in (0, 100)"),
        ("--law pd_mu --overshoot 10", "--mu: required for law pd_mu"),
        ("--law pd_mu --mu 0.8 --psi 1 --overshoot 10", "--psi: law pd_mu has no parameter psi"),
        ("--law pdd_half --psi 1", "give either --zeta or a target"),
        ("--law pdd_half --psi 1 --zeta 1 --overshoot 10", "give either --zeta or a target"),
        ("--law pd --overshoot 10 --kp 0.25", "--kp and --inertia: give both"),
        ("--law pd --zeta 1 --yaml x.yaml", "--yaml: needs --kp and --inertia"),
        ("--law pd --zeta 1 --kp -0.25 --inertia 1e-3", "kp=-0.25: must be in (0, inf)"),
        ("--law pd --zeta -1", "zeta=-1.0"),
        ("--law pdd_half --psi 2 --as-pd-zeta 0", "as-PD zeta=0.0"),
        ("--law pd_mu --mu 1.9 --overshoot 2", "nearest reachable value is 8.4"),
    ],
)
def test_tune_bad_input_exits_2_with_a_message(
    argv: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert tune_main(argv.split()) == 2
    err = capsys.readouterr().err
    assert err.startswith("fracpd-tune: ")
    assert message in err


def test_maps_writes_npz_pngs_and_loci(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert maps_main(["--out", str(tmp_path), *COARSE, "--workers", "2"]) == 0
    out = capsys.readouterr()
    assert "pd_mu: 81 simulations" in out.out
    assert "pdd_half [" in out.err  # the progress bar
    for law in ("pd_mu", "pdd_half"):
        step_map = StepMap.load(tmp_path / f"{law}_maps.npz")
        assert step_map.stable.shape == (9, 9)
        loci = np.load(tmp_path / f"{law}_loci.npz")
        assert loci["free"].shape == (5, 9)
        for kind in ("surface", "contour"):
            for index in ("settling_time", "rise_time", "overshoot_pct", "settling_energy"):
                assert (tmp_path / f"{law}_{index}_{kind}.png").stat().st_size > 10_000
        assert (tmp_path / f"{law}_loci.png").exists()


def test_maps_without_plots_and_bad_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["--out", str(tmp_path), "--law", "pd_mu", *COARSE, "--no-plots", "--no-loci"]
    assert maps_main([*argv, "--workers", "1"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pd_mu_maps.npz"]
    assert maps_main([*argv, "--phi-step", "0"]) == 2
    assert "--phi-step 0: must be in (0, 8]" in capsys.readouterr().err
    assert maps_main([*argv, "--workers", "0"]) == 2
    assert "--workers=0" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("", encoding="utf-8")
    assert maps_main(["--out", str(blocker), "--no-plots"]) == 2
    assert f"--out {blocker}: exists and is not a directory" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("main", "argv", "message"),
    [
        (maps_main, ["--mu-step", "3"], "--mu-step 3: must be in (0, 2]"),
        (maps_main, ["--workers", "0"], "--workers=0: must be an integer >= 1"),
        (bode_main, ["--sample-time", "-1"], "--sample-time -1: must be finite and > 0"),
        (bode_main, ["--memory", "0"], "--memory 0: must be an integer >= 1"),
        (bode_main, ["--kp", "nan"], "--kp nan: must be finite and > 0"),
    ],
)
def test_a_bad_option_is_refused_before_the_output_folder_is_made(
    main: Callable[[list[str]], int],
    argv: list[str],
    message: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["--out", str(tmp_path / "out"), *argv]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_bode_writes_the_summary_and_plots(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert bode_main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "fair_pd_for_pdd_half" in out
    summary = json.loads((tmp_path / "bode_summary.json").read_text(encoding="utf-8"))
    pdd = summary["laws"]["pdd_half"]
    assert pdd["gl_dc_gain"] == pytest.approx(3.1771, abs=1e-4)
    assert pdd["effective_stiffness_nm_per_rad"] == pytest.approx(0.654, abs=1e-3)
    assert summary["dts"]["pdd_half"]["printed"]["e_max"] == 0.789
    assert summary["dts"]["fair_pd_for_pdd_half"]["kp"] == pytest.approx(0.654, abs=1e-3)
    data = np.load(tmp_path / "bode_data.npz")
    assert data["pdd_half_open_loop_implemented"].dtype == np.complex128
    assert data["pd_omega_rad_s"].shape == data["pd_controller"].shape
    assert (tmp_path / "bode_open_loop.png").exists()
    assert (tmp_path / "bode_controller.png").exists()
    assert bode_main(["--out", str(tmp_path), "--memory", "0", "--no-dts"]) == 2
    assert "--memory 0: must be an integer >= 1" in capsys.readouterr().err


def test_progress_bar_without_a_terminal_prints_tenths() -> None:
    stream = io.StringIO()
    bar = ProgressBar("pd_mu", 100, stream)
    for _ in range(100):
        bar.advance(1)
    bar.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 11  # the first sample, then each tenth
    assert lines[-1].startswith("pd_mu [" + "#" * 30 + "] 100 % 100/100 sims")


def test_console_scripts_are_installed() -> None:
    bin_dir = Path(sys.executable).parent
    for name in ("fracpd-maps", "fracpd-tune", "fracpd-bode"):
        result = subprocess.run(
            [str(bin_dir / name), "--help"], capture_output=True, text=True, check=True
        )
        assert f"usage: {name}" in result.stdout
