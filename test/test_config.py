"""The settings parser of config.py: declared types, bounds and nested blocks, and the
refusals a user sees for each kind of mistake. Pure core."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import pytest

from where_pkg.config import (ConfigError, parse_settings, refuse_unknown, require, setting,
                              settings_to_dict, span_setting)


@dataclass(frozen=True)
class Inner:
    radius: float = setting(0.5, above=0.0, unit="m")


@dataclass(frozen=True)
class Walk:
    speed: tuple[float, float] = span_setting((0.5, 1.5), positive=True)
    pause: tuple[float, float] = span_setting((0.0, 2.0))
    at: tuple[float, float] = span_setting((-1.0, 1.0), strict=True)
    path: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class Sample:
    rate: float = setting(30.0, above=0.0, maximum=120.0, unit="Hz")
    frames: int = setting(3, minimum=1)
    share: float = setting(0.5, minimum=0.0, below=1.0)
    loop: bool = False
    mode: Literal["fast", "exact"] = "exact"
    size: tuple[int, int] = (640, 480)
    weights: tuple[float, ...] = ()
    limit: float | None = None
    label: str = "a"
    inner: Inner = field(default_factory=Inner)
    walks: tuple[Walk, ...] = ()

    def validate(self, where: str) -> None:
        require(self.frames <= 100 * self.rate, where, "frames", self.frames,
                "must be at most 100 s of frames")


def test_the_defaults_and_the_stated_values_in_their_types():
    assert parse_settings(Sample, {}, "s") == Sample()
    got = parse_settings(Sample, {"rate": 15, "frames": 4.0, "mode": "fast", "size": [320, 240],
                                  "weights": [1, 2.5], "limit": 3, "inner": {"radius": 1}},
                         "s")
    assert got == Sample(15.0, 4, mode="fast", size=(320, 240), weights=(1.0, 2.5),
                         limit=3.0, inner=Inner(1.0))
    assert isinstance(got.frames, int) and isinstance(got.rate, float)
    assert isinstance(got.size[0], int)
    assert parse_settings(Sample, {"limit": None}, "s").limit is None


@pytest.mark.parametrize("raw, message", [
    ({"rte": 10}, r"s: unknown key\(s\) \['rte'\] .*did you mean 'rate'\?"),
    ({"colour": 1}, r"unknown key\(s\) \['colour'\] \(known: \[.*\]\)$"),
    ({"rate": 0}, r"s.rate: must be in \(0, 120\] Hz, got 0.0"),
    ({"rate": 121}, r"s.rate: must be in \(0, 120\] Hz, got 121.0"),
    ({"frames": 0}, r"s.frames: must be a whole number >= 1, got 0"),
    ({"frames": 2.5}, r"s.frames: must be a whole number >= 1, got 2.5"),
    ({"share": 1.0}, r"s.share: must be in \[0, 1\), got 1.0"),
    ({"rate": float("inf")}, r"s.rate: must be a finite number, got inf"),
    ({"rate": True}, r"s.rate: must be a finite number, got True"),
    ({"rate": "fast"}, r"s.rate: must be a finite number, got 'fast'"),
    ({"loop": "yes"}, r"s.loop: must be true or false, got 'yes'"),
    ({"mode": "quick"}, r"s.mode: must be one of \['fast', 'exact'\], got 'quick'"),
    ({"size": [640]}, r"s.size: need a list of 2 numbers, got \[640\]"),
    ({"size": [640, 4.5]}, r"s.size: must be a whole number, got 4.5"),
    ({"weights": 3}, r"s.weights: need a list of numbers, got 3"),
    ({"limit": "none"}, r"s.limit: must be a finite number, got 'none'"),
    ({"label": 3}, r"s.label: must be a string, got 3"),
    ({"inner": 3}, r"s.inner: must be a mapping, got 3"),
    ({"inner": {"radius": -1}}, r"s.inner.radius: must be > 0 m, got -1.0"),
    ({"inner": {"radios": 1}}, r"s.inner: unknown key\(s\) \['radios'\].*'radius'"),
    ({"rate": 0.01, "frames": 2}, r"s.frames: must be at most 100 s of frames, got 2"),
    ({"walks": {"speed": 1}}, r"s.walks: need a list of mappings, got \{'speed': 1\}"),
    ({"walks": [{}, {"sped": 1}]}, r"s.walks\[1\]: unknown key\(s\) \['sped'\]"),
    ({"walks": [{"speed": [1.5, 0.5]}]},
     r"s.walks\[0\].speed: need \[min, max\] with min <= max, got \[1.5, 0.5\]"),
    ({"walks": [{"speed": 0}]}, r"s.walks\[0\].speed: must be > 0, got 0"),
    ({"walks": [{"speed": [1, "x"]}]}, r"s.walks\[0\].speed: must be a finite number, got 'x'"),
    ({"walks": [{"pause": [-1, 2]}]}, r"s.walks\[0\].pause: must be >= 0, got \[-1, 2\]"),
    ({"walks": [{"at": 1}]}, r"s.walks\[0\].at: need \[min, max\] with min < max, got 1"),
    ({"walks": [{"path": [[1, 2], [3]]}]},
     r"s.walks\[0\].path\[1\]: need a list of 2 numbers, got \[3\]"),
])
def test_a_bad_value_is_refused_naming_key_and_value(raw, message):
    with pytest.raises(ConfigError, match=message):
        parse_settings(Sample, raw, "s")


def test_spans_read_a_number_as_min_equal_max_and_allow_negatives_only_when_strict():
    walk = parse_settings(Walk, {"speed": 1, "pause": [0, 0], "at": [-3, -2]}, "w")
    assert walk == Walk(speed=(1.0, 1.0), pause=(0.0, 0.0), at=(-3.0, -2.0))
    assert isinstance(walk.speed[0], float)


def test_a_block_that_is_no_mapping_is_refused():
    with pytest.raises(ConfigError, match=r"s: must be a mapping, got \[1\]"):
        parse_settings(Sample, [1], "s")


def test_only_what_differs_from_the_defaults_is_written_and_reads_back():
    settings = parse_settings(Sample, {"rate": 15, "size": [320, 240], "inner": {"radius": 2},
                                       "label": "a"}, "s")
    written = settings_to_dict(settings)
    assert written == {"rate": 15.0, "size": [320, 240], "inner": {"radius": 2.0}}
    assert parse_settings(Sample, written, "s") == settings
    assert settings_to_dict(Sample()) == {}


def test_unknown_keys_name_the_closest_known_one_only_when_close():
    with pytest.raises(ConfigError, match=r"did you mean 'sensors'\?"):
        refuse_unknown({"sensor": 1}, {"sensors", "pairs", "fusion"}, "layout")
    with pytest.raises(ConfigError, match=r"did you mean 'pairs' for 'pair', 'sensors' for "
                                          r"'sensor'\?"):
        refuse_unknown({"sensor": 1, "pair": 2, "zzz": 3}, {"sensors", "pairs"}, "layout")
    with pytest.raises(ConfigError) as err:
        refuse_unknown({"zzz": 1}, {"sensors", "pairs"}, "layout")
    assert "did you mean" not in str(err.value)
