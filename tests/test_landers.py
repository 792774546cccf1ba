"""Lander profiles: built-ins with sources, user TOML files, clear errors."""

from __future__ import annotations

import pytest

from hdabench.model.landers import builtin_profiles, get_lander, load_profiles
from hdabench.util.errors import InputError


def test_builtins_have_a_source_for_every_number():
    profiles = builtin_profiles()
    assert {"nova-c", "alhat", "apollo-lm"} <= set(profiles)
    for p in profiles.values():
        for key in (
            "footprint_diameter_m",
            "pad_diameter_m",
            "n_pads",
            "max_slope_deg",
            "max_roughness_m",
            "dispersion_sigma_m",
            "shadow_is_hazard",
        ):
            assert p.sources[key], (p.name, key)


def test_published_figures():
    nova = get_lander("nova-c")
    assert (nova.max_slope_deg, nova.max_roughness_m) == (10.0, 0.30)
    assert "Getchius" in nova.sources["max_slope_deg"]
    alhat = get_lander("alhat")
    assert (alhat.footprint_diameter_m, alhat.pad_diameter_m, alhat.max_slope_deg, alhat.max_roughness_m) == (
        3.0,
        0.3,
        10.0,
        0.3,
    )


def test_user_toml(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text(
        "[hopper]\nfootprint_diameter_m = 2.0\npad_diameter_m = 0.2\nn_pads = 3\nmax_slope_deg = 15\n"
        "max_roughness_m = 0.2\ndispersion_sigma_m = 0.5\nshadow_is_hazard = false\n"
        '[hopper.sources]\nmax_slope_deg = "our spec"\n'
    )
    p = get_lander("hopper", f)
    assert p.n_pads == 3 and p.sources["max_slope_deg"] == "our spec" and p.sources["n_pads"] == "assumed"
    assert get_lander(str(f)).name == "hopper"
    assert "hopper" in load_profiles(f)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[x]\nfootprint_diameter_m = 'big'\n", "footprint_diameter_m"),
        (
            "[x]\nfootprint_diameter_m = 2\npad_diameter_m = 0.2\nn_pads = 2\nmax_slope_deg = 1\n"
            "max_roughness_m = 1\ndispersion_sigma_m = 1\n",
            "n_pads",
        ),
        ("[x]\nfoo = 1\n", "unknown field"),
        ("not toml [[[", "not a valid TOML"),
    ],
)
def test_bad_toml_is_named(tmp_path, text, needle):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(InputError, match=needle) as err:
        load_profiles(f)
    assert "bad.toml" in str(err.value)


def test_unknown_lander_did_you_mean():
    with pytest.raises(InputError, match="did you mean 'apollo-lm'"):
        get_lander("apollo")
