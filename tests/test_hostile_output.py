"""Output folders stay whole: staged inside the folder, committed all or nothing under a
lock, stale files of earlier runs removed (only those robustjump wrote), strays of killed
runs cleaned; killed (SIGKILL) at random points of the write step, a folder holds one run's
files or the other's, never a mix."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hostile.util import SRC

from robustjump.core import io as rio
from robustjump.errors import OutputError


def _write(stage: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        (stage / name).write_text(text)


def _contents(out: Path) -> dict[str, str]:
    return {p.name: p.read_text() for p in sorted(out.iterdir())
            if not p.name.startswith(".robustjump-")}


def test_staging_is_inside_the_folder_and_the_parent_is_untouched(tmp_path):
    parent = tmp_path / "home"
    out = parent / "res"
    out.mkdir(parents=True)
    before = sorted(p.name for p in parent.iterdir())
    with rio.staged_output(out) as stage:
        assert stage.parent == out and stage.name.startswith(".robustjump-stage-")
        assert sorted(p.name for p in parent.iterdir()) == before
        _write(stage, {"a.txt": "1"})
    assert sorted(p.name for p in parent.iterdir()) == before
    assert _contents(out) == {"a.txt": "1"}
    assert sorted(p.name for p in out.iterdir()) == [".robustjump-manifest.json", "a.txt"]


def test_stale_files_of_the_same_command_go_and_foreign_files_stay(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "mine.txt").write_text("user")
    with rio.staged_output(out, owner="reproduce", supersedes=None) as s:
        _write(s, {"summary.json": "1", "fig11.png": "1", "fig3.png": "1"})
    with rio.staged_output(out, owner="validate") as s:
        _write(s, {"validation.json": "1"})
    with rio.staged_output(out, owner="preimage") as s:
        _write(s, {"preimage.npz": "1"})
    with rio.staged_output(out, owner="validate") as s:  # replaces only its own files
        _write(s, {"validation.json": "2"})
    assert _contents(out) == {"mine.txt": "user", "summary.json": "1", "fig11.png": "1",
                              "fig3.png": "1", "validation.json": "2", "preimage.npz": "1"}
    with rio.staged_output(out, owner="reproduce", supersedes=None) as s:
        _write(s, {"summary.json": "2", "fig3.png": "2"})
    # the new run supersedes everything robustjump wrote (fig11, the old validation)
    assert _contents(out) == {"mine.txt": "user", "summary.json": "2", "fig3.png": "2"}
    assert rio.read_manifest(out) == {"summary.json": "reproduce", "fig3.png": "reproduce"}


def test_a_failed_move_restores_every_previous_file(tmp_path, monkeypatch):
    out = tmp_path / "o"
    out.mkdir()
    old = {f"f{i}.txt": f"old{i}" for i in range(12)}
    with rio.staged_output(out, owner="x") as s:
        _write(s, old)
    manifest = (out / ".robustjump-manifest.json").read_bytes()
    real = os.replace
    calls = {"n": 0}

    def flaky(src, dst):
        calls["n"] += 1
        if calls["n"] == 17:  # after all 12 old files went aside and 4 new ones came in
            raise PermissionError(13, "Permission denied")
        return real(src, dst)

    monkeypatch.setattr(os, "replace", flaky)
    with pytest.raises(OutputError, match="previous files are kept"):
        with rio.staged_output(out, owner="x") as s:
            _write(s, {f"f{i}.txt": f"new{i}" for i in range(12)})
    monkeypatch.setattr(os, "replace", real)
    assert _contents(out) == old
    assert (out / ".robustjump-manifest.json").read_bytes() == manifest
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == [
        ".robustjump-manifest.json"]


@pytest.mark.parametrize("exc", [ValueError("boom"), KeyboardInterrupt()])
def test_a_failed_block_leaves_the_folder_as_it_was(tmp_path, exc):
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep.txt").write_text("k")
    with pytest.raises(type(exc)):
        with rio.staged_output(out) as s:
            _write(s, {"keep.txt": "new"})
            raise exc
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    fresh = tmp_path / "a" / "b"
    with pytest.raises(type(exc)):
        with rio.staged_output(fresh) as s:
            raise exc
    assert not (tmp_path / "a").exists()


@pytest.mark.parametrize("kind", ["file", "dangling", "under-file", "empty"])
def test_unusable_folders_are_refused(tmp_path, kind):
    target = {"file": tmp_path / "f", "dangling": tmp_path / "l",
              "under-file": tmp_path / "f" / "x", "empty": ""}[kind]
    (tmp_path / "f").write_text("mine")
    (tmp_path / "l").symlink_to(tmp_path / "nowhere")
    with pytest.raises(OutputError):
        with rio.staged_output(target):
            raise AssertionError("not reached")
    assert (tmp_path / "f").read_text() == "mine"


def test_strays_of_killed_runs_are_cleaned_and_live_ones_kept(tmp_path):
    import fcntl

    out = tmp_path / "o"
    out.mkdir()
    dead = out / ".robustjump-stage-999999-abc"
    dead.mkdir()
    (dead / "summary.json").write_text("half")
    (out / ".robustjump-backup-xyz").mkdir()
    (out / ".robustjump-tmp-123").write_text("")
    live = out / ".robustjump-stage-1-live"
    live.mkdir()
    fd = os.open(live / ".robustjump-alive", os.O_CREAT | os.O_RDWR)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        with rio.staged_output(out) as s:
            _write(s, {"a": "1"})
        names = sorted(p.name for p in out.iterdir())
        assert names == [".robustjump-manifest.json", ".robustjump-stage-1-live", "a"]
    finally:
        os.close(fd)


def test_a_cut_commit_is_rolled_back_from_its_journal(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    with rio.staged_output(out, owner="x") as s:
        _write(s, {"a": "old", "b": "old"})
    # a commit killed after moving a aside and the new a in
    stage = out / ".robustjump-stage-999999-k"
    backup = out / ".robustjump-backup-k"
    stage.mkdir()
    backup.mkdir()
    (stage / "b").write_text("new")
    os.replace(out / "a", backup / "a")
    (out / "a").write_text("new")
    (out / ".robustjump-commit.json").write_text(json.dumps(
        {"stage": stage.name, "backup": backup.name, "new": ["a", "b"],
         "manifest": {"a": "x", "b": "x"}}))
    rio.recover_output(out)
    assert _contents(out) == {"a": "old", "b": "old"}
    assert sorted(p.name for p in out.iterdir()) == [".robustjump-manifest.json", "a", "b"]


_WRITER = """
import sys
from robustjump.core.io import staged_output
out, gen = sys.argv[1], sys.argv[2]
with staged_output(out, owner="w") as stage:
    for i in range(6):
        (stage / f"f{i}.txt").write_text(gen)
    if gen == "new":
        (stage / "extra.txt").write_text(gen)
"""


def _writer(out: Path, gen: str, delay: float) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(SRC), "ROBUSTJUMP_TEST_WRITE_DELAY": str(delay)}
    return subprocess.Popen([sys.executable, "-c", _WRITER, str(out), gen], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _whole(out: Path) -> str:
    files = _contents(out)
    old = {f"f{i}.txt": "old" for i in range(6)}
    new = {**{f"f{i}.txt": "new" for i in range(6)}, "extra.txt": "new"}
    assert files in (old, new), files
    return "old" if files == old else "new"


def test_sigkill_at_random_points_of_the_write_step(tmp_path):
    rng = random.Random(7)
    seen = set()
    for k in range(5):
        out = tmp_path / f"o{k}"
        p = _writer(out, "old", 0.0)
        assert p.wait(timeout=120) == 0, p.stderr.read()
        p.stderr.close()
        p = _writer(out, "new", 0.15)
        # the import takes a second or more; the commit pauses 0.15 s at each of ~14 steps
        deadline = time.time() + 60
        while not any(q.name.startswith(".robustjump-backup-") for q in out.iterdir()):
            assert time.time() < deadline and p.poll() is None
            time.sleep(0.01)
        time.sleep(rng.uniform(0.0, 2.0))
        p.send_signal(signal.SIGKILL)
        p.wait()
        p.stderr.close()
        rio.recover_output(out)  # what the next run into the folder does first
        seen.add(_whole(out))
        assert not [q for q in out.iterdir() if q.name.startswith(".robustjump-")
                    and q.name != ".robustjump-manifest.json"]
    assert seen  # every kill left one whole generation


def test_two_runs_into_one_folder_serialise(tmp_path):
    out = tmp_path / "o"
    p = _writer(out, "old", 0.0)
    assert p.wait(timeout=120) == 0
    p.stderr.close()
    a, b = _writer(out, "new", 0.05), _writer(out, "old", 0.05)
    assert a.wait(timeout=120) == 0 and b.wait(timeout=120) == 0
    for q in (a, b):
        q.stderr.close()
    _whole(out)
    assert sorted(q.name for q in out.iterdir() if q.name.startswith(".")) == [
        ".robustjump-manifest.json"]


# --------------------------------------------------------------------------- determinism
def test_the_same_command_writes_the_same_bytes(tmp_path):
    from robustjump.cli import main

    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        assert main(["preimage", "--resolution", "24", "--no-nominal", "--quiet",
                     "--out", str(out)]) == 0
    a, b = outs
    assert (a / "fig3_preimage.png").read_bytes() == (b / "fig3_preimage.png").read_bytes()
    assert (a / ".robustjump-manifest.json").read_bytes() == \
        (b / ".robustjump-manifest.json").read_bytes()
    with np.load(a / "preimage.npz") as za, np.load(b / "preimage.npz") as zb:
        assert sorted(za.files) == sorted(zb.files)
        for key in za.files:
            np.testing.assert_array_equal(za[key], zb[key])
