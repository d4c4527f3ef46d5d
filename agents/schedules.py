"""The scripted schedules, re-exported from :mod:`yarn_env.policies.schedules` (where they live,
so that the library needs nothing from ``agents``)."""
from yarn_env.policies.schedules import SCHEDULES, Phase, ScheduleAgent, get_agent

__all__ = ["SCHEDULES", "Phase", "ScheduleAgent", "get_agent"]
