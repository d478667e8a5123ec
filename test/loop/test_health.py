from fracpd_ros.loop.health import Health, Severity


def test_health_level_is_the_worst_new_event_or_standing_condition() -> None:
    health = Health({"rejected": Severity.WARN, "failed": Severity.ERROR, "ticks": Severity.OK})
    health.count("ticks", amount=100)
    assert health.report().level is Severity.OK
    health.count("rejected", "points[1].time_from_start")
    report = health.report()
    assert report.level is Severity.WARN
    assert "1 rejected (points[1].time_from_start)" in report.message
    assert ("rejected", "1") in report.values
    assert health.report().level is Severity.OK  # nothing new since the last report
    health.condition("watchdog", Severity.ERROR, "no joint state")
    assert health.report().level is Severity.ERROR
    health.condition("watchdog", Severity.ERROR)
    assert health.report().message == "ok"
