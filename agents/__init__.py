"""Scripted agents for the piecing environment (stable-baselines3's ``predict`` interface)."""
from .schedules import SCHEDULES, ScheduleAgent, get_agent

__all__ = ["SCHEDULES", "ScheduleAgent", "get_agent"]
