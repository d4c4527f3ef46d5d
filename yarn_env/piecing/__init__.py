"""The piecing task around the simulator: the guide hook, contact, the task's reward and
termination, the Gymnasium environment, rendering and replays."""
