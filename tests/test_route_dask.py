"""Routes on Dask: the cache, a worker that dies, runs killed midway, any number of workers."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robustjump.routes.config import RouteConfig
from robustjump.routes.distributed import candidates, evaluate_field, evaluate_task
from robustjump.routes.jump import JumpResult

pytest.importorskip("dask.distributed")

import cloudpickle  # noqa: E402  (installed with dask)
from dask.distributed import Client, LocalCluster  # noqa: E402

#: Three pegs in a line: 3 distinct offsets in reach, 6 jumps (the fourth is screened out).
TINY_TOML = """
[planner]
thetadot_limit = 5.0

[field]
pegs = [[0.0, 0.0], [2.0, -1.0], [4.0, -2.0]]
start = 0
goal = 2

[route]
samples = 200
resolution = [120, 96]
starts = 2
beam_width = 2
shots = 0
scp_max_iter = 3
"""

SRC = Path(__file__).resolve().parents[1] / "src"
cloudpickle.register_pickle_by_value(sys.modules[__name__])


def kill_once(marker: str, scenario, offset, end, route, cache):  # noqa: ANN001, ANN201
    """A task that kills its worker process the first time it runs (the marker file)."""
    flag = Path(marker)
    if not flag.exists() and end == 2 and offset[0] > 0:
        flag.write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return evaluate_task(scenario, offset, end, route, cache)


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def cfg(tmp_path_factory) -> tuple[RouteConfig, Path]:
    path = tmp_path_factory.mktemp("route") / "tiny.toml"
    path.write_text(TINY_TOML)
    return RouteConfig.from_toml(path), path


@pytest.fixture(scope="module")
def reference(client, cfg, tmp_path_factory):
    c, _ = cfg
    cache = tmp_path_factory.mktemp("cache")
    seen: list[tuple[int, int]] = []
    ev = evaluate_field(c.build_field(), c.scenario, c.route, client=client, cache=cache,
                        progress=lambda d, t: seen.append((d, t)))
    return ev, cache, seen


def test_every_jump_is_evaluated_once_and_cached(reference, client, cfg):
    ev, cache, seen = reference
    c, _ = cfg
    n = len(candidates(c.build_field(), c.scenario).jumps)
    assert n == 6 and len(ev.results) == n and ev.computed == n and ev.cache_hits == 0
    assert ev.screened == 1
    assert seen[0] == (0, n) and seen[-1] == (n, n)
    assert sorted(p.name for p in cache.glob("*.json")) == sorted(
        f"{r.key}.json" for r in ev.results)
    again = evaluate_field(c.build_field(), c.scenario, c.route, client=client, cache=cache)
    assert again.cache_hits == n and again.computed == 0
    assert [r.to_dict() for r in again.results] == [r.to_dict() for r in ev.results]
    assert again.seconds < 0.5 * ev.seconds


def test_a_worker_that_dies_loses_only_its_task(reference, client, cfg, tmp_path):
    ev, cache, _ = reference
    c, _ = cfg
    mine = tmp_path / "cache"
    mine.mkdir()
    keep = [r for r in ev.results if not (r.offset[0] > 0 and r.end == 2)]
    assert 0 < len(keep) < len(ev.results) - 1
    for r in keep:  # the others are computed, one of them by a worker that dies
        (mine / f"{r.key}.json").write_bytes((cache / f"{r.key}.json").read_bytes())
    marker = tmp_path / "killed"

    def task(*args):  # noqa: ANN002, ANN202
        return kill_once(str(marker), *args)

    got = evaluate_field(c.build_field(), c.scenario, c.route, client=client, cache=mine,
                         task=task)
    assert marker.exists()  # one worker did die
    assert got.computed == len(ev.results) - len(keep) and got.cache_hits == len(keep)
    strip = [{**r.to_dict(), "seconds": 0} for r in got.results]
    assert strip == [{**r.to_dict(), "seconds": 0} for r in ev.results]
    client.wait_for_workers(2, timeout=60)


def _cli(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    # SIGINT back to its default: a test run started in the background inherits it ignored
    return subprocess.Popen([sys.executable, "-m", "robustjump", "route", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _hits(stdout: str) -> int:
    return int(stdout.split("cache hits: ")[1].split(")")[0])


def _idle(client: Client) -> None:
    """Wait until no worker runs a task (those of a killed client finish and are cached)."""
    deadline = time.monotonic() + 120
    while any(client.run(lambda dask_worker: dask_worker.state.executing_count).values()):
        assert time.monotonic() < deadline
        time.sleep(0.1)


def _interrupt(args: list[str], cache: Path, sig: int, after: int) -> None:
    proc = _cli(args)
    deadline = time.monotonic() + 120
    while len(list(cache.glob("*.json"))) < after and proc.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == (130 if sig == signal.SIGINT else -signal.SIGKILL), err


def test_a_run_killed_midway_resumes_to_the_same_route(client, cfg, tmp_path):
    """SIGINT, then SIGKILL of the command, then a rerun: the same route.json as a run not
    interrupted (on a cluster of its own with one worker), the finished jumps loaded from the
    cache, not recomputed."""
    _, path = cfg
    whole = _cli(["--config", str(path), "--out", str(tmp_path / "a"), "--workers", "1"])
    out, err = whole.communicate(timeout=300)
    assert whole.returncode == 0, err
    assert _hits(out) == 0
    cache = tmp_path / "cache-b"
    address = client.scheduler.address
    args = ["--config", str(path), "--out", str(tmp_path / "b"), "--scheduler", address,
            "--cache", str(cache)]
    _interrupt(args, cache, signal.SIGINT, 1)
    _interrupt(args, cache, signal.SIGKILL, 3)
    _idle(client)
    assert not (tmp_path / "b" / "route.json").exists()
    done = len(list(cache.glob("*.json")))
    assert 3 <= done <= 6
    rerun = _cli(args)
    out, err = rerun.communicate(timeout=300)
    assert rerun.returncode == 0, err
    assert _hits(out) == done
    run = json.loads((tmp_path / "b" / "run.json").read_text())
    assert run["cache_hits"] == done and run["computed"] == 6 - done
    a = (tmp_path / "a" / "route.json").read_bytes()
    assert (tmp_path / "b" / "route.json").read_bytes() == a
    for name in ("fig_route.png", "route.gif", "report.md"):
        assert (tmp_path / "b" / name).stat().st_size > 0
    doc = json.loads(a)
    assert set(doc["routes"]) == {"most_robust", "fewest_jumps", "arbitrary_plans"}
    assert len(doc["jumps"]) == 6


def test_ctrl_c_ends_a_busy_local_cluster_at_once(cfg, tmp_path):
    """SIGINT while the workers of the command's own cluster are in the middle of their
    tasks: exit 130 within 2 s, one line on stderr, the worker processes ended, no
    route.json, and every cached jump whole."""
    psutil = pytest.importorskip("psutil")
    _, path = cfg
    slow = tmp_path / "slow.toml"  # each jump spends seconds in its Monte-Carlo
    slow.write_text(path.read_text().replace("samples = 200", "samples = 1000000"))
    cache, out = tmp_path / "cache", tmp_path / "out"
    proc = _cli(["--config", str(slow), "--out", str(out), "--cache", str(cache),
                 "--workers", "2"])
    deadline = time.monotonic() + 180
    while not list(cache.glob("*.json")) and proc.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    assert proc.poll() is None  # two workers in jumps 2 and 3 of 6
    workers = [p for p in psutil.Process(proc.pid).children(recursive=True)
               if "spawn_main" in " ".join(p.cmdline())]
    assert len(workers) == 2
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    waited = time.monotonic() - t0
    assert proc.returncode == 130, err
    assert waited <= 2.0, (waited, err)
    assert err.strip().count("\n") == 0 and "interrupted" in err, err
    _, alive = psutil.wait_procs(workers, timeout=2.0)
    assert not alive
    assert not (out / "route.json").exists()
    files = list(cache.glob("*.json"))
    assert 1 <= len(files) < 6
    for f in files:
        assert JumpResult.load(f).key == f.stem
