"""The ``robustjump preimage`` command: files written, bad input reported in one line."""

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from robustjump.cli import main


def test_writes_npz_and_figure(tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["preimage", "--out", str(out), "--resolution", "48"]) == 0
    with np.load(out / "preimage.npz") as z:
        assert z["theta0"].shape == (48,)
        assert z["thetadot0"].shape == (48,)
        for key in ("distance", "catch_time", "inside"):
            assert z[key].shape == (48, 48)
        assert z["inside"].dtype == bool
        np.testing.assert_array_equal(z["inside"], z["distance"] <= 0.1)
        assert z["theta0"][0] == pytest.approx(-np.pi) and z["thetadot0"][-1] == 12.0
    with Image.open(out / "fig3_preimage.png") as im:
        assert im.size[0] > 500 and im.size[1] > 400
    text = capsys.readouterr().out
    assert "preimage.npz" in text and "fig3_preimage.png" in text
    assert "inside the preimage" in text and "-3.055817" in text
    assert not list(tmp_path.glob(".res.partial-*"))  # staging folder cleaned up


def _one_line_error(capsys, argv, match, status=2):
    assert main(argv) == status
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    assert match in err, err
    return err


def test_bad_config_is_one_line_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot]\nlength = -1.0\n")
    _one_line_error(capsys, ["preimage", "--config", str(bad), "--out", str(tmp_path / "o")],
                    "robot.length")
    assert not (tmp_path / "o").exists()
    broken = tmp_path / "broken.toml"
    broken.write_text("[robot\nlength = 1\n")
    _one_line_error(capsys, ["preimage", "--config", str(broken)], "not valid TOML")
    _one_line_error(capsys, ["preimage", "--config", str(tmp_path / "none.toml")],
                    "cannot read config file")


def test_unreachable_peg_and_outside_nominal(tmp_path, capsys):
    far = tmp_path / "far.toml"
    far.write_text("[jump]\npeg_offset = [0.0, 30.0]\n")
    _one_line_error(capsys, ["preimage", "--config", str(far), "--out", str(tmp_path / "o"),
                             "--resolution", "20"], "cannot be reached", status=3)
    off = tmp_path / "off.toml"
    off.write_text("[nominal]\nthetadot0 = -3.2\n")
    _one_line_error(capsys, ["preimage", "--config", str(off), "--out", str(tmp_path / "o"),
                             "--resolution", "20"], "nearest preimage state", status=3)
    assert not (tmp_path / "o").exists()


def test_bad_resolution_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["preimage", "--resolution", "1"])
    assert exc.value.code == 2
    assert "--resolution" in capsys.readouterr().err


def test_module_entry_point_reports_bad_config(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[jump]\ncatch_end = 3\n")
    proc = subprocess.run(
        [sys.executable, "-m", "robustjump", "preimage", "--config", str(bad)],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "jump.catch_end" in proc.stderr
    assert "Traceback" not in proc.stderr
