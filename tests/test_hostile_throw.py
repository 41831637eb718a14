"""Hostile throw scenarios: every key of every section given values of the wrong kind, out
of range or beyond floating point is refused at load, with one stderr line naming the key
and exit 2, in-process, quickly and within 1 GB."""

from __future__ import annotations

import pytest
from hostile.util import assert_refused, run_inprocess

NUMBERS = {"nan": "nan", "negative": "-1.0", "string": '"x"', "list": "[]", "bool": "true",
           "inf": "inf"}
PAIRS = {"nan": "[nan, 1.0]", "negative": "[-1.0, 1.0]", "zero": "[0.0, 0.0]",
         "string": '["x", 1]', "short": "[1.0]", "long": "[1.0, 2.0, 3.0]",
         "scalar": "1.0", "huge": "[1e300, 1e300]"}
STATES = {"nan": "[nan, 0, 0, 0]", "short": "[0, 0, 0]", "scalar": "3", "empty": "[]",
          "fast": "[0, 0, 50, 50]", "huge-rate": "[0, 0, 1e300, 0]", "string": '["a", 0, 0, 0]'}
#: (section, key) -> the values it refuses; "huge" pairs only where a range bounds them.
KEYS = {
    ("arm", "link_lengths"): PAIRS, ("arm", "link_masses"): PAIRS,
    ("arm", "torque_limits"): PAIRS,
    ("arm", "joint_rate_limits"): {k: v for k, v in PAIRS.items() if k != "huge"},
    ("arm", "ball_mass"): {**NUMBERS, "huge": "1e300"},
    ("arm", "gravity"): {**NUMBERS, "zero": "0.0"},
    ("target", "x"): {k: NUMBERS[k] for k in ("nan", "string", "list", "bool", "inf")},
    ("target", "y"): {k: NUMBERS[k] for k in ("nan", "string", "list", "bool", "inf")},
    ("target", "half_width"): {**NUMBERS, "zero": "0.0"},
    ("release", "delay_max"): {**NUMBERS, "zero": "0.0", "over-window": "0.6"},
    ("start", "state"): STATES,
    ("synthesis", "dt"): {**NUMBERS, "zero": "0.0", "huge": "1e300", "tiny": "1e-300"},
    ("synthesis", "max_window"): {**NUMBERS, "zero": "0.0", "huge": "1e300"},
    ("synthesis", "swing_patience"): {**NUMBERS, "float": "1.5", "huge": "1e300"},
    ("nominal", "release"): {**{k: v for k, v in STATES.items() if k != "fast"},
                             "word": '"fast"', "misses": "[1e9, 0, 0, 0]"},
}


@pytest.fixture(scope="module", autouse=True)
def _warm():
    """Load the command's modules once, outside the measured cases."""
    import robustjump.cli  # noqa: F401
    import robustjump.commands.reproduce_throw  # noqa: F401
    import robustjump.throwing.budget  # noqa: F401
    import robustjump.throwing.scenario  # noqa: F401


CASES = {f"{s}.{k}-{name}": (s, k, v) for (s, k), values in KEYS.items()
         for name, v in values.items()}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_bad_throw_value_is_refused_at_load(tmp_path, case):
    section, key, value = CASES[case]
    cfg = tmp_path / "t.toml"
    cfg.write_text(f'system = "throw"\n[{section}]\n{key} = {value}\n')
    res = run_inprocess(["reproduce", "--config", str(cfg), "--out", str(tmp_path / "o")])
    named = "synthesis.max_window" if case == "synthesis.dt-huge" else f"{section}.{key}"
    assert_refused(res, 2, named)
    assert not (tmp_path / "o").exists()
