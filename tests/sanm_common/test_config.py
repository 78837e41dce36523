import pytest

from sanm_common.config import field_defaults, flatten, load_params, load_params_file, nest
from sanm_common.errors import ConfigError


def test_nest_flatten_inverse():
    d = {"plant": {"m0": 1.0, "rho": [1.0, 2.0]}, "sanm": {"enabled": True}}
    assert nest(flatten(d)) == d


def test_layering_later_files_override(tmp_path):
    a = tmp_path / "a.yaml"
    b = tmp_path / "b.yaml"
    a.write_text("/**:\n  ros__parameters:\n    plant: {m0: 1.0, n: 3}\n")
    b.write_text("/**:\n  ros__parameters:\n    plant: {m0: 5.0}\n")
    assert load_params([a, b])["plant"] == {"m0": 5.0, "n": 3}


@pytest.mark.parametrize("text, needle", [
    ("plant: {m0: 1}\n", "ros__parameters"),
    ("[1, 2\n", "not valid YAML"),
    ("- 1\n", "mapping"),
])
def test_bad_files_name_the_problem(tmp_path, text, needle):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=needle):
        load_params_file(f)


def test_missing_file():
    with pytest.raises(ConfigError, match="not found"):
        load_params_file("/nonexistent/x.yaml")


def test_misspelt_reference_parameter_is_named_not_ignored():
    from sanm_common.reference import Reference
    good = {"type": "paper_circle", "paper_circle": {"centre": [0.0, 0.0], "radius": 4.0, "period": 10.0,
                                                     "height": 1.0}}
    Reference.from_dict(good)
    with pytest.raises(ConfigError, match="unknown parameter reference.paper_circle.radius_m"):
        Reference.from_dict({**good, "paper_circle": {**good["paper_circle"], "radius_m": 4.0}})
    with pytest.raises(ConfigError, match="unknown parameter reference.tpye"):
        Reference.from_dict({**good, "tpye": "hover"})


def test_tracked_section_names_the_first_unread_key():
    from sanm_common.config import Tracked
    t = Tracked({"a": 1, "b": 2, "c": 3})
    assert t["a"] == 1 and "b" in t and t.get("zz", 5) == 5
    with pytest.raises(ConfigError, match=r"unknown parameter s\.c$"):
        t.check_all_read("s")


def test_the_link_and_live_sections_are_sections():
    """A scenario file may carry the radio link (sanm_common.link) and a node the live view's
    parameters; a misspelt section is still named."""
    import pytest as _pytest
    from sanm_common.config import check_sections
    from sanm_common.errors import ConfigError
    check_sections({"link": {"downlink": {"latency": 0.01}}, "live": {"port": 8765}, "sim": {}}, "f.yaml")
    with _pytest.raises(ConfigError, match="unknown section 'lnik'"):
        check_sections({"lnik": {}}, "f.yaml")


def test_field_defaults_are_a_dataclass_defaults_in_field_order():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class P:
        b: float = 0.5
        a: str = "x"

    @dataclass(frozen=True)
    class Q:
        a: float

    assert list(field_defaults(P).items()) == [("b", 0.5), ("a", "x")]
    with pytest.raises(TypeError, match="Q.a has no default"):
        field_defaults(Q)


def test_the_fast_loader_reads_every_config_file_as_the_pure_python_one():
    """load_params_file's loader (libyaml's CSafeLoader where PyYAML has it) gives every
    file under config/ exactly the document yaml.SafeLoader gives."""
    import yaml
    from pathlib import Path
    from sanm_common import config
    files = sorted((Path(__file__).resolve().parents[2] / "config").rglob("*.yaml"))
    assert files
    for f in files:
        text = f.read_text()
        assert yaml.load(text, Loader=config._SAFE_LOADER) == yaml.load(text, Loader=yaml.SafeLoader), f
