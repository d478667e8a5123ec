from __future__ import annotations

from typing import TYPE_CHECKING

import pytest

from fracpd_ros.bringup import BringupError, cli

if TYPE_CHECKING:
    from pathlib import Path


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--alpha", "0.7"], "--alpha 0.7: must be in (0, 0.5)"),
        (["--t-fin", "nan"], "--t-fin nan: must be a finite real number"),
        (["--t-fin", "0"], "--t-fin 0: must be in (0, inf)"),
        (["--theta-r", "0"], "--theta-r 0: must be nonzero"),
        (["--theta-r", "1e10"], "--theta-r 1e+10: must be in [-1e+09, 1e+09]"),
        (["--t-fin", "2e6"], "--t-fin 2e+06: must be in [0, 1e+06]"),
        (["--timeout", "-1"], "--timeout -1: must be a finite time > 0 s"),
        (["--domain-id", "400"], "--domain-id 400: must be in 0..232"),
        (["--json", "/nonexistent/dir/run.json"], "--json /nonexistent/dir/run.json: must be"),
        (["--law", "pid"], "argument --law: invalid choice: 'pid'"),
    ],
)
def test_bad_options_exit_2_naming_the_flag_before_any_work(
    argv: list[str],
    message: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    with pytest.raises(SystemExit) as exit_info:
        cli.main(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # nothing created


def test_an_existing_bag_or_a_file_in_the_way_is_refused_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "bags" / "pd").mkdir(parents=True)
    with pytest.raises(SystemExit):
        cli.main(["--law", "pd", "--bag", str(tmp_path / "bags")])
    assert f"--bag: {tmp_path / 'bags' / 'pd'} already exist" in capsys.readouterr().err
    assert [p.name for p in (tmp_path / "bags").iterdir()] == ["pd"]
    # The work folder of an earlier run, kept with its bags, is not overwritten either.
    with pytest.raises(SystemExit):
        cli.main(["--law", "pd", "--keep-logs", str(tmp_path)])
    assert "--keep-logs: " in capsys.readouterr().err
    (tmp_path / "logs").write_text("")
    with pytest.raises(SystemExit):
        cli.main(["--keep-logs", str(tmp_path / "logs")])
    assert "--keep-logs" in capsys.readouterr().err


def test_the_work_folder_is_removed_when_a_run_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))

    def fail(_options: object, _stop: object, work: Path) -> None:
        (work / "pd").mkdir()
        msg = "controller_node: exit status 1"
        raise BringupError(msg)

    monkeypatch.setattr(cli, "run_laws", fail)
    assert cli.main(["--law", "pd"]) == 1
    assert "controller_node: exit status 1" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
