"""Hostile throws: scenarios no swing or carry can throw, each refused through the CLI.

Draws ``--scenarios`` throw scenarios from a seeded generator of hostile classes -- tiny
torque limits, baskets far too high or too far, tiny joint-rate limits, a delay bound ``D``
longer than the window searched, short links, a heavy ball, heavy links, a fixed
``nominal.release`` far beyond the energy the torques can give, and mixtures of these --
and runs each as its own ``python -m robustjump reproduce --config FILE`` process
(interpreter start included, as a user sees it).  For each it prints the class, the exit
status, the number of stderr lines, the wall time and the peak memory (the child's
maximum resident set) against the hardening targets of ``--budget`` s (10 by default) and
``--memory`` MB (1024), and the error line.

A hostile case passes (``refused``) when it exits 2 (bad input) or 3 (no answer) with one
stderr line within both budgets (``over`` when it exceeds one); a case that completes
(exit 0) is reported as ``thrown`` (the generator drew a throwable scenario: not a
failure, but it took the whole run).  The summary counts each outcome and gives the
slowest refusal and the largest peak memory.

Usage::

    python benchmarks/bench_throw_refusals.py [--scenarios 40] [--seed 0] [--budget 10]
        [--memory 1024] [--only 3,7] [--out refusals.json]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

CLASSES = ("torque-tiny", "basket-high", "basket-far", "rates-tiny", "delay-long",
           "links-short", "ball-heavy", "links-heavy", "nominal-energy", "mixed")


def _toml(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(float(value)) if isinstance(value, float) else str(value)


def to_toml(data: dict[str, Any]) -> str:
    """A throw scenario's data as TOML text."""
    lines = ['system = "throw"']
    for section, table in data.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {_toml(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def energetic_release(y_speed: float) -> list[float]:
    """A release state of the embedded arm landing at the basket centre (2.5, 0) with the
    tip rising at ``y_speed`` m/s: its energy grows with the square of that speed."""
    from robustjump.throwing.arm import ThrowingArm

    arm = ThrowingArm()
    q = np.array([0.3, 0.8])
    (px, py), _ = arm.tip(np.r_[q, 0.0, 0.0])
    g = arm.gravity
    t_cross = (y_speed + math.sqrt(y_speed**2 + 2 * g * py)) / g
    v = np.array([(2.5 - px) / t_cross, y_speed])
    qd = np.linalg.solve(arm.tip_jacobian(q), v)
    return [float(v) for v in np.r_[q, qd]]


def generate(count: int, seed: int) -> list[tuple[str, dict[str, Any]]]:
    """``count`` hostile scenarios (class, ``ThrowScenario.from_dict`` data), reproducibly."""
    rng = np.random.default_rng(seed)
    out: list[tuple[str, dict[str, Any]]] = []

    def logu(lo: float, hi: float) -> float:
        return float(10 ** rng.uniform(math.log10(lo), math.log10(hi)))

    for i in range(count):
        kind = CLASSES[i % len(CLASSES)]
        data: dict[str, dict[str, Any]] = {"arm": {}, "target": {}}
        if kind in ("torque-tiny", "mixed"):
            s = logu(1e-9, 0.05)
            data["arm"]["torque_limits"] = [40.0 * s, 20.0 * s]
        if kind in ("basket-high", "mixed"):
            data["target"]["y"] = logu(8.0, 1e4)
        if kind == "basket-far":
            data["target"]["x"] = logu(60.0, 1e4)
        if kind == "rates-tiny":
            r = logu(1e-4, 0.5)
            data["arm"]["joint_rate_limits"] = [r, r]
        if kind == "delay-long":  # longer than the longest window searched
            data["release"] = {"delay_max": float(rng.uniform(0.6, 5.0))}
            data["synthesis"] = {"max_window": 0.5}
        if kind == "links-short":
            data["arm"]["link_lengths"] = [logu(1e-3, 0.05)] * 2
        if kind in ("ball-heavy", "mixed"):
            data["arm"]["ball_mass"] = logu(50.0, 1e5)
        if kind == "links-heavy":
            data["arm"]["link_masses"] = [logu(100.0, 1e5), logu(100.0, 1e5)]
        if kind == "nominal-energy":  # rates allowed, energy out of the torques' reach
            data["arm"]["joint_rate_limits"] = [2e4, 2e4]
            data["nominal"] = {"release": energetic_release(float(rng.uniform(300.0, 3000.0)))}
        out.append((kind, {k: v for k, v in data.items() if v}))
    return out


def run_one(kind: str, data: dict[str, Any], folder: Path) -> dict[str, Any]:
    """``python -m robustjump reproduce`` on one scenario in a child process; never raises.

    The wall time includes the interpreter start; the peak memory is the child's maximum
    resident set (``wait4``).
    """
    cfg = folder / "throw.toml"
    cfg.write_text(to_toml(data))
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", ""),
           "PYTHONHASHSEED": "0"}
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "robustjump", "reproduce", "--config",
                             str(cfg), "--out", str(folder / "o"), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    assert proc.stderr is not None
    err = proc.stderr.read().decode("utf-8", "replace")
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    proc.stderr.close()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    return {"kind": kind, "scenario": data, "status": proc.returncode, "lines": len(lines),
            "error": lines[-1] if lines else "", "seconds": seconds,
            "peak_mb": usage.ru_maxrss / 1024.0}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--budget", type=float, default=10.0, help="s per refusal (target 10)")
    ap.add_argument("--memory", type=float, default=1024.0,
                    help="MB of peak memory per refusal (target 1024)")
    ap.add_argument("--only", default=None, help="comma-separated scenario indices to run")
    ap.add_argument("--out", default=None, help="write every row as JSON here")
    args = ap.parse_args()
    todo = list(enumerate(generate(args.scenarios, args.seed)))
    if args.only:
        keep = {int(k) for k in args.only.split(",")}
        todo = [(i, d) for i, d in todo if i in keep]
    rows = []
    print(f"load: {os.getloadavg()[0]:.2f}; targets {args.budget:g} s and {args.memory:g} MB "
          "per refusal (interpreter start included)")
    for i, (kind, data) in todo:
        with tempfile.TemporaryDirectory() as tmp:
            row = run_one(kind, data, Path(tmp))
        ok = row["status"] in (2, 3) and row["lines"] == 1
        within = row["seconds"] <= args.budget and row["peak_mb"] <= args.memory
        row["outcome"] = ("thrown" if row["status"] == 0 else
                          "refused" if ok and within else
                          "over" if ok else "bad")
        rows.append(row)
        print(f"{i:3d} {kind:14s} exit {row['status']} lines {row['lines']} "
              f"{row['seconds']:6.2f} s / {args.budget:g} {row['peak_mb']:6.0f} MB / "
              f"{args.memory:g} {row['outcome']:7s} {row['error'][:150]}", flush=True)
    counts = {k: sum(r["outcome"] == k for r in rows) for k in ("refused", "over", "bad",
                                                                   "thrown")}
    refusals = [r for r in rows if r["outcome"] in ("refused", "over")]
    print(f"{counts}; slowest refusal {max((r['seconds'] for r in refusals), default=0.0):.2f} s"
          f"; largest peak {max((r['peak_mb'] for r in refusals), default=0.0):.0f} MB; "
          f"load: {os.getloadavg()[0]:.2f}")
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=1))
    return 0 if counts["over"] == 0 and counts["bad"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
