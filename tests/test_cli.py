"""The ``dct-drake`` command line."""

import json
import subprocess
import sys

import pytest

from dct_drake import __version__
from dct_drake.cli import main
from dct_drake.models import scenarios_dir


def test_version_and_help(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert __version__ in capsys.readouterr().out
    assert main([]) == 0
    out = capsys.readouterr().out
    for command in ("run", "demo", "verify"):
        assert command in out


def test_console_script_is_installed():
    result = subprocess.run(
        [sys.executable, "-m", "dct_drake.cli", "--version"], capture_output=True, text=True
    )
    assert result.returncode == 0
    assert __version__ in result.stdout


def _short_scenario(tmp_path, text=""):
    source = (scenarios_dir() / "mixed_disturbance.yaml").read_text()
    demo = scenarios_dir() / "demos" / "approach.csv"
    source = source.replace("demonstration: demos/approach.csv", f"demonstration: {demo}")
    source = source.replace("duration_s: 12.0", "duration_s: 0.5")
    path = tmp_path / "short.yaml"
    path.write_text(source + text)
    return path


def test_run_writes_metrics_and_log(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(_short_scenario(tmp_path)), "--out", str(out), "--no-plots"]) == 0
    summary = capsys.readouterr().out
    assert "mixed_disturbance [dct, seed 0]" in summary
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["method"] == "dct"
    assert metrics["sim_duration_s"] == pytest.approx(0.5, abs=0.011)
    assert (out / "log.npz").is_file()


def test_run_rejects_bad_input_with_a_message(tmp_path, capsys):
    bad = _short_scenario(tmp_path).read_text().replace("duration_s: 0.5", "duration_s: -1.0")
    path = tmp_path / "bad.yaml"
    path.write_text(bad)
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    error = capsys.readouterr().err
    assert "bad.yaml" in error and "duration_s" in error

    assert main(["run", str(tmp_path / "missing.yaml")]) == 2
    assert "missing.yaml" in capsys.readouterr().err

    assert main(["run", str(_short_scenario(tmp_path)), "--method", "nope"]) == 2
    assert "unknown method 'nope'" in capsys.readouterr().err


def test_run_override_sets_a_field_and_names_a_bad_one(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["run", str(_short_scenario(tmp_path)), "--out", str(out), "--no-plots",
            "--override", "duration_s=0.3"]
    assert main(argv) == 0
    assert json.loads((out / "metrics.json").read_text())["sim_duration_s"] == pytest.approx(
        0.3, abs=0.011)
    capsys.readouterr()
    assert main(argv[:-1] + ["perception.noise.extrinsic_bias_angle_rad=1.0"]) == 2
    assert "perception.noise.extrinsic_bias_angle_rad" in capsys.readouterr().err


def test_verify_passes_for_defaults_and_fails_for_bad_gains(capsys):
    assert main(["verify"]) == 0
    assert "verification passed" in capsys.readouterr().out
    assert main(["verify", "--k", "-1"]) != 0


def test_run_writes_a_self_contained_meshcat_replay(tmp_path, capsys):
    html = tmp_path / "replay.html"
    args = ["run", str(_short_scenario(tmp_path)), "--out", str(tmp_path / "o"), "--no-plots",
            "--html", str(html)]
    assert main(args) == 0
    text = html.read_text()
    assert text.lstrip().lower().startswith("<!doctype html") or "<html" in text[:1000].lower()
    # The recording carries the scene and its animation, not a link to a live server.
    assert len(text) > 100_000
    assert "animation" in text.lower()
