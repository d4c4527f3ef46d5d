"""yarn_env: a 3D ANCF yarn simulator and a Gymnasium environment for yarn piecing."""
__version__ = "0.1.0"
