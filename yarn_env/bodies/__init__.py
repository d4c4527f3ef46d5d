"""Rigid bodies the yarn meets: their scene specs, the guide hook's geometry, distance
kernels. Below physics: nothing here imports the physics, the scene module or a task."""
