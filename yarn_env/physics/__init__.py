"""The physics of the yarn: elements, materials, the model and its compiled kernels."""
