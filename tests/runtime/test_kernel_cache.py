"""numba's cache is keyed by the kernel sources (:mod:`yarn_env.kernel_cache`): an edit of a
compiled callee in another module than its cached caller runs the new code."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from yarn_env import kernel_cache

ROOT = Path(__file__).resolve().parents[2]

# a cached caller (physics.contact_kernels.contact_tolerance) whose callee lives in another
# module (bodies.distance_kernels.signed_distance): the deepest penetration of one point
# pressed into a plane, through the tolerance it sets
PROBE = """
import numpy as np
import yarn_env
from yarn_env.bodies.geometry import pack
from yarn_env.bodies.spec import BodySpec
from yarn_env.physics import contact_kernels as ck
geo = pack([BodySpec(name="floor", shape="plane", point=(0.0, 0.0, 0.0),
                     normal=(0.0, 0.0, 1.0))])
q = np.array([0.0, 0.0, 1e-4, 1.0, 0.0, 0.0, 0.01, 0.0, 1e-4, 1.0, 0.0, 0.0])
S = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
prm = np.array([3e-4, 1e8, 5e-6, 1e-4, 0.5, 1.0, 3e-4, 1.0])
cand, bounds = np.zeros(1, dtype=np.int64), np.zeros(2, dtype=np.int64)
buf = np.zeros((3, ck.N_ROW))
print(ck.contact_tolerance(q, np.zeros(12), 1, 6, S, np.full(2, 0.005),
                           np.array([0, 1, 2, 3]), 0.01 / 3, geo.P, geo.B, prm, cand, bounds,
                           buf, 1.0))
print(yarn_env.KERNEL_CACHE)
"""


def _run(pkg: Path, cache: Path) -> list[str]:
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(pkg), "NUMBA_CACHE_DIR": str(cache),
           "YARN_ENV_WARMUP": "0", "HOME": str(cache)}
    # run in the copy's folder: the copy, not the checkout, is what `import yarn_env` finds
    out = subprocess.run([sys.executable, "-c", PROBE + "print(yarn_env.__file__)"], env=env,
                         capture_output=True, text=True, check=True, cwd=pkg)
    value, where, source = out.stdout.split()
    assert source.startswith(str(pkg)), source
    return [value, where]


def test_an_edited_callee_in_another_module_runs_new_code(tmp_path):
    pkg = tmp_path / "pkg"
    shutil.copytree(ROOT / "yarn_env", pkg / "yarn_env",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    shutil.copytree(ROOT / "scenes", pkg / "scenes")      # as beside a checkout's package
    cache = tmp_path / "cache"
    first, where = _run(pkg, cache)
    assert abs(float(first) - 2e-4) < 1e-12     # penetration 0.3 - 0.1 mm (relative tolerance 1)
    again, where_again = _run(pkg, cache)       # unchanged sources: the same folder, loaded
    assert again == first and where_again == where
    callee = pkg / "yarn_env" / "bodies" / "distance_kernels.py"
    text = callee.read_text()
    old = "        return (x - px) * nx + (y - py) * ny + (z - pz) * nz, nx, ny, nz, 0.0, 0"
    assert old in text
    callee.write_text(text.replace(old, old.replace("* nz, nx", "* nz - 1e-4, nx")))
    edited, where_edited = _run(pkg, cache)
    assert where_edited != where                 # a new key, compiled afresh
    assert abs(float(edited) - 3e-4) < 1e-12     # the plane 0.1 mm higher: the new callee


def test_the_key_changes_with_a_kernel_source_only(tmp_path):
    pkg = tmp_path / "yarn_env"
    shutil.copytree(ROOT / "yarn_env", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    key = kernel_cache.source_key(pkg)
    (pkg / "bundled.py").write_text((pkg / "bundled.py").read_text() + "\n# a comment\n")
    if b"numba" not in (pkg / "bundled.py").read_bytes():
        assert kernel_cache.source_key(pkg) == key      # no compiled code in it
    kernels = pkg / "physics" / "contact_kernels.py"
    kernels.write_text(kernels.read_text() + "\n")
    assert kernel_cache.source_key(pkg) != key
