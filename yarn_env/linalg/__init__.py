"""Linear algebra of the model's matrices: the node-banded layout, its LAPACK band LU
(:mod:`.banded`) and the compiled block-tridiagonal LU of the Newton step (:mod:`.block_lu`)."""
