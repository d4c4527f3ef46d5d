"""The scripted schedules, re-exported from :mod:`yarn_env.piecing.schedules` (where they live,
so that the library needs nothing from ``agents``)."""
from yarn_env.piecing.schedules import SCHEDULES, Phase, ScheduleAgent, get_agent

__all__ = ["SCHEDULES", "Phase", "ScheduleAgent", "get_agent"]
