"""The playback clock of a recorded PSN (where_pkg.openni.playback). Pure core, but for the
recordings' headers, written by the package's own recorder."""
import itertools
import math

import pytest

from where_pkg.config import ConfigError
from where_pkg.openni.oni_file import read_oni_header
from where_pkg.openni.playback import (PlaybackClock, clock_from_param, origins, pace,
                                       playback_clock, schedule, shared_clock)


def test_a_frame_plays_at_its_recorded_time_on_the_common_start():
    clock = PlaybackClock(start=1000.0, origin=2.0, speed=1.0, length=10.0)
    assert clock.due(2.0) == 1000.0
    assert clock.due(2.5) == 1000.5
    assert clock.due(1.9) is None                       # before the start: not played
    assert clock.due(2.5, loop=1) == pytest.approx(1010.5)
    assert PlaybackClock(1000.0, 2.0, speed=2.0).due(3.0) == 1000.5
    assert PlaybackClock(1000.0, 2.0, speed=0.5).due(3.0) == 1002.0


def test_a_frame_is_waited_for_shown_or_skipped_when_too_late():
    period = 1 / 30
    assert pace(due=10.0, now=9.99, period=period) == pytest.approx(0.01)
    assert pace(due=10.0, now=10.02, period=period) == 0.0       # late by less than a frame
    assert pace(due=10.0, now=10.05, period=period) is None      # skipped, not shown late


def test_bad_clocks_are_refused():
    with pytest.raises(ValueError, match="speed: must be > 0, got 0"):
        PlaybackClock(0.0, speed=0.0)
    with pytest.raises(ValueError, match="start: must be finite, got nan"):
        PlaybackClock(math.nan)
    with pytest.raises(ValueError, match="length: must be > 0 s"):
        PlaybackClock(0.0, length=0.0)


def test_a_schedule_plays_from_the_origin_and_loops_every_frame_again():
    stamps = [0.0, 0.5, 1.0, 1.5]
    clock = PlaybackClock(start=100.0, origin=0.5, speed=1.0, length=2.0)
    assert list(schedule(stamps, clock)) == [(1, 100.0), (2, 100.5), (3, 101.0)]
    looped = list(itertools.islice(schedule(stamps, clock, loop=True), 7))
    # The second pass plays the frames before the origin too: 2 s of recording later.
    assert looped[3:] == [(0, 101.5), (1, 102.0), (2, 102.5), (3, 103.0)]
    assert [i for i, _ in schedule(stamps, PlaybackClock(0.0, 0.5), loop=True)] == [1, 2, 3]


def test_a_clock_goes_through_the_parameter_server_and_back():
    clock = PlaybackClock(start=100.0, origin=0.5, speed=2.0, length=2.0)
    assert clock_from_param(clock.to_param(loop=True), "~clock") == (clock, True)
    assert clock_from_param(PlaybackClock(1.0).to_param(False), "~clock") == (
        PlaybackClock(1.0), False)
    with pytest.raises(ConfigError, match=r"~clock: need a playback clock .* got 3"):
        clock_from_param(3, "~clock")
    with pytest.raises(ConfigError, match="~clock: speed: must be > 0, got -1.0"):
        clock_from_param({"start": 0, "origin": 0, "speed": -1}, "~clock")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    import os

    from where_pkg.depth.recording import record_scenario
    from where_pkg.sim.single import load_named_scenario

    from conftest import CONFIG
    walk = load_named_scenario(os.path.join(CONFIG, "scenarios", "paper_walk.yaml"))
    folder = tmp_path_factory.mktemp("psn")
    files = record_scenario(walk.with_overrides(duration=1.0), str(folder), (160, 120),
                            empty_frames=0)
    return [read_oni_header(f) for f in files if f.endswith(".oni")]


def test_the_clock_of_recordings_made_together(recorded):
    clock = playback_clock(recorded, start=500.0)
    first = min(h.first_timestamp_us for h in recorded) / 1e6
    assert clock.origin == first and clock.speed == 1.0
    assert clock.length == pytest.approx(30 / 30)                 # 30 frames at 30 Hz
    assert clock.due(first + 0.5) == pytest.approx(500.5)
    offset = playback_clock(recorded, 500.0, offset=0.4, speed=2.0)
    assert offset.due(first + 0.4) == 500.0 and offset.due(first + 0.3) is None
    with pytest.raises(ConfigError, match=r"start_offset: must be in \[0, 1.000\) s"):
        playback_clock(recorded, 500.0, offset=1.5)
    with pytest.raises(ConfigError, match="no recording to play"):
        playback_clock([], 500.0)


def test_recordings_on_clocks_of_their_own_start_together(recorded):
    import dataclasses

    own = [dataclasses.replace(h, first_timestamp_us=h.first_timestamp_us + k * 3_600_000_000,
                               last_timestamp_us=h.last_timestamp_us + k * 3_600_000_000)
           for k, h in enumerate(recorded)]        # each device counting from its own start
    assert shared_clock(recorded) and not shared_clock(own)
    assert len(set(origins(recorded, 0.2))) == 1
    assert origins(own, 0.2) == pytest.approx([h.first_timestamp_us / 1e6 + 0.2 for h in own])
    assert playback_clock(own, 0.0).length == pytest.approx(1.0)   # one pass, not an hour
