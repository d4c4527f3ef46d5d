"""The yarn's physics: elements, material, force terms and their compiled kernels, and the
frozen :class:`~yarn_env.physics.model.Model` built from a scene."""
