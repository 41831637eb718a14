"""The README stays true: quick-start commands, the configuration reference, the API example."""

import re
from pathlib import Path

from robustjump import Scenario

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text("utf-8")
CONFIG_REFERENCE = (ROOT / "docs" / "configuration.md").read_text("utf-8")


def _blocks(lang, text=README):
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def test_quick_start_commands_come_first_and_match_ci():
    bash = _blocks("bash")
    assert "robustjump reproduce" in bash[0]
    test_cmd = bash[1].strip()
    assert test_cmd.endswith("pytest -q")
    ci = (ROOT / ".ci" / "run").read_text("utf-8")
    assert test_cmd in ci


def test_every_configuration_key_is_documented():
    (toml,) = [b for b in _blocks("toml", CONFIG_REFERENCE) if "[robot]" in b]
    for section, values in Scenario.paper().to_dict().items():
        assert f"[{section}]" in toml, section
        body = toml.split(f"[{section}]", 1)[1].split("\n[", 1)[0]
        for key in values:
            assert re.search(rf"(?m)^{key} = .*#", body), f"{section}.{key} undocumented"


def test_configuration_reference_is_the_embedded_scenario(tmp_path):
    (toml,) = [b for b in _blocks("toml", CONFIG_REFERENCE) if "[robot]" in b]
    path = tmp_path / "readme.toml"
    path.write_text(toml, "utf-8")
    assert Scenario.from_toml(path) == Scenario.paper()


def test_readme_links_to_the_configuration_reference():
    assert "docs/configuration.md" in README


def test_python_api_example_runs():
    code = _blocks("python")[0]
    exec(compile(code, "README.md", "exec"), {})
