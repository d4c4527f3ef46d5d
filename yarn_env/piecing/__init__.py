"""The piecing task around the simulator: contact with the guide hook, the task's reward and
termination, the Gymnasium environment and its vector form, randomized scenes, frames and
rendering. (The hook's geometry is in :mod:`yarn_env.bodies`, the agents in
:mod:`yarn_env.policies`, replays in :mod:`yarn_env.tools.replay`; the old module paths here
stay aliases.)"""
