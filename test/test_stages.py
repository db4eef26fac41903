"""The stage times a live node reports in /diagnostics (where_pkg.live.stages). Pure core."""
import pytest

from where_pkg.live.stages import StageTimes


def test_each_stage_reports_its_own_median_and_p99_in_ms():
    stages = StageTimes(("grab", "detect"), window=100)
    for k in range(100):
        stages.record(grab=0.001 * (k + 1), detect=0.002)
    p = stages.percentiles()
    assert p["grab"][0] == pytest.approx(50.5) and p["grab"][1] == pytest.approx(99.01)
    assert p["detect"] == pytest.approx((2.0, 2.0))
    values = stages.diagnostic_values()
    assert values["detect_p50_ms"] == "2.000" and values["grab_p99_ms"] == "99.010"


def test_only_the_window_is_kept_and_a_stage_left_out_has_no_figure():
    stages = StageTimes(("wait", "fuse"), window=3)
    for value in (1.0, 1.0, 1.0, 0.001, 0.001, 0.001):
        stages.record(fuse=value)
    assert stages.percentiles() == {"fuse": pytest.approx((1.0, 1.0))}
    assert (stages.count("fuse"), stages.count("wait")) == (3, 0)
    assert "wait_p50_ms" not in stages.diagnostic_values()


def test_bad_stages_are_refused_naming_them():
    with pytest.raises(ValueError, match=r"unknown stage\(s\) \['render'\]"):
        StageTimes(("grab",)).record(render=0.1)
    with pytest.raises(ValueError, match="distinct names"):
        StageTimes(("a", "a"))
    with pytest.raises(ValueError, match="window: must be >= 1, got 0"):
        StageTimes(("a",), window=0)
