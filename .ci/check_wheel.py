"""CI: a normal (non-editable) install works on its own.

Builds the wheel, installs it into a fresh virtual environment (with the
system site-packages, so nothing is downloaded; ``--no-deps``), and from a
folder outside the repository checks that

* the wheel holds every module of ``yarn_env/`` (``yarn_env.training`` among them, with
  its hyperparameter files), every file of ``scenes/`` (as ``yarn_env/scenes/``) and no
  other top-level package (``agents`` stays in the source checkout);
* ``import yarn_env`` and the whole ``yarn-env`` parser (``train`` and ``evaluate``
  included) import neither torch nor stable-baselines3;
* the venv imports the wheel's ``yarn_env`` (not the editable one), whose
  version is the distribution's;
* ``gymnasium.make("yarn_env:yarn_env/YarnPiecing-v0")`` builds the default
  scene from package data, with ``spec.max_episode_steps`` 40;
* ``yarn-env simulate paper_drop --json`` runs the bundled scene by name,
  ``yarn-env --version`` prints the version, an unknown name is one error line
  listing the bundled names;
* ``yarn-env replay paper_piecing --agent table3`` hooks the yarn with
  ``agents`` made unimportable (the library needs nothing from it);
* ``yarn-env replay paper_piecing --agent trained`` runs the shipped trained agent
  without ``agents`` and torch, or, where the repository ships none, exits 2 with
  "no shipped trained agent in this installation";
* ``python -m yarn_env.scenes.place_hook paper_piecing`` (the script that
  ships with the scenes) prints the hook pose;
* ``yarn-env train`` trains a tiny PPO run (128 environment steps) into a temporary
  folder with the wheel's hyperparameter file, and ``yarn-env evaluate --agent DIR
  --episodes 2 --json`` evaluates it; both exit 0 (torch and stable-baselines3 come from
  the system site-packages).

    python .ci/check_wheel.py        # from the repository root; exit 0 when all hold
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run(cmd, cwd, expect=0, **kw) -> subprocess.CompletedProcess:
    """Run ``cmd``; fail with its output unless it exits with ``expect`` (None: any status)."""
    t0 = time.perf_counter()
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, **kw)
    print(f"  {' '.join(str(c) for c in cmd).replace(chr(10), ' ')[:110]}  -> {proc.returncode} ({time.perf_counter() - t0:.1f} s)")
    if expect is not None and proc.returncode != expect:
        sys.exit(f"check_wheel: expected exit {expect}, got {proc.returncode}\n"
                 f"stdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}")
    return proc


def source_copy(dest: Path) -> Path:
    """The repository's files (tracked, and untracked ones git does not ignore) copied
    to ``dest``: the build then sees no stale ``build/`` folder and leaves none here."""
    listed = run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT).stdout
    for name in filter(None, listed.split("\0")):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    return dest


def build_wheel(src: Path, dist: Path) -> Path:
    """The wheel of the source tree ``src``, built without build isolation when this
    Python has the build requirements (no download), else with it."""
    cmd = [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", dist, src]
    try:
        import setuptools
        import wheel  # noqa: F401
        if int(setuptools.__version__.split(".")[0]) >= 68:
            cmd.insert(4, "--no-build-isolation")
    except ImportError:
        pass
    run(cmd, cwd=dist.parent)
    wheels = sorted(dist.glob("yarn_env-*.whl"))
    if len(wheels) != 1:
        sys.exit(f"check_wheel: expected one wheel in {dist}, found {wheels}")
    return wheels[0]


def check_contents(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    if tops != {"yarn_env"}:
        sys.exit(f"check_wheel: the wheel's top-level entries are {sorted(tops)}, expected only yarn_env")
    want = {p.relative_to(ROOT).as_posix() for p in (ROOT / "yarn_env").rglob("*.py")
            if "__pycache__" not in p.parts}
    want |= {"yarn_env/scenes/" + p.name for p in (ROOT / "scenes").iterdir() if p.is_file()}
    want |= {p.relative_to(ROOT).as_posix()
             for p in (ROOT / "yarn_env" / "policies" / "trained").rglob("*")
             if p.is_file()}  # the shipped trained agent, where there is one
    want |= {p.relative_to(ROOT).as_posix() for p in (ROOT / "yarn_env" / "training" / "hyperparams").glob("*.yml")}
    missing = sorted(want - names)
    if missing:
        sys.exit(f"check_wheel: the wheel lacks {missing} (pyproject.toml [tool.setuptools] packages "
                 "or package-data)")
    print(f"  wheel: {len(names)} files, every module of yarn_env/ and file of scenes/, the training "
          "hyperparameter files, no agents")


CHECK_ENV = r"""
import importlib.metadata, json, sys
from pathlib import Path
import gymnasium as gym
env = gym.make("yarn_env:yarn_env/YarnPiecing-v0")       # no `import yarn_env` before
import yarn_env
from yarn_env.scene.bundled import bundled_scenes, scenes_dir
obs, info = env.reset(seed=0)
print(json.dumps({
    "file": yarn_env.__file__, "version": yarn_env.__version__,
    "dist_version": importlib.metadata.version("yarn_env"),
    "max_episode_steps": env.spec.max_episode_steps,
    "env_steps": env.unwrapped.max_episode_steps,
    "scene_source": env.unwrapped.scene.source, "scenes_dir": str(scenes_dir()),
    "scenes": list(bundled_scenes()), "obs_shape": list(obs.shape)}))
"""

NO_TORCH_AT_IMPORT = r"""
import sys
import yarn_env
from yarn_env.tools.cli import build_parser
parser = build_parser()                         # every sub-command, train and evaluate included
heavy = sorted(m for m in ("torch", "stable_baselines3") if m in sys.modules)
sys.exit(f"import yarn_env / the yarn-env parser imported {heavy}" if heavy else 0)
"""

#: a tiny training run: PPO, one env, 128 steps in rollouts of 32, one evaluation episode
TINY_TRAIN = ["--scene", "paper_piecing", "--algo", "ppo", "--n-envs", "1", "--n-steps", "32",
              "--steps", "128", "--hp", "batch_size=32", "--hp", "n_epochs=1", "--eval-freq", "128",
              "--eval-episodes", "1", "--checkpoint-freq", "0", "--set", "gripper.ramp=0.01"]

REPLAY_WITHOUT_AGENTS = r"""
import sys
sys.modules["agents"] = None   # any `import agents` now fails
sys.modules["torch"] = None    # and `import torch`: a shipped agent runs in NumPy
from yarn_env.tools.cli import main
sys.exit(main(["replay", "paper_piecing", "--agent", sys.argv[1], "--json"]))
"""


def check_train_and_evaluate(cli: Path, away: Path, folder: Path, site: Path, env: dict) -> None:
    """``yarn-env train`` (:data:`TINY_TRAIN`) into ``folder``, then ``yarn-env evaluate`` of
    it, both run in ``away`` with the venv's ``cli``; the run read the wheel's
    hyperparameter file (under ``site``)."""
    run([cli, "train", *TINY_TRAIN, "--out", folder], cwd=away, env=env)
    cfg = json.loads((folder / "config.json").read_text())
    if not (cfg["complete"] and cfg["total_timesteps"] == 128 and (folder / "model.zip").is_file()):
        sys.exit(f"check_wheel: yarn-env train left complete={cfg['complete']}, total_timesteps="
                 f"{cfg['total_timesteps']}, model.zip {(folder / 'model.zip').is_file()} (expected a "
                 "complete run of 128 steps with its model.zip)")
    if not Path(cfg["hyperparams"]["file"]).resolve().is_relative_to(site):
        sys.exit(f"check_wheel: yarn-env train read {cfg['hyperparams']['file']}, not the wheel's file in {site}")
    res = json.loads(run([cli, "evaluate", "--agent", folder, "--episodes", "2", "--json"], cwd=away,
                         env=env).stdout)
    if res["episodes"] != 2 or len(res["per_episode"]) != 2 or res["scene"] != "paper_piecing":
        sys.exit(f"check_wheel: yarn-env evaluate gave {res['episodes']} episodes on {res['scene']}, "
                 "expected 2 on paper_piecing")
    print(f"  yarn-env train: 128 steps, {Path(cfg['hyperparams']['file']).name} from the wheel; "
          f"yarn-env evaluate --json: {res['episodes']} episodes, success {res['success_rate']:.0%}")


def main() -> int:
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="yarn_env_wheel_") as tmp:
        tmp = Path(tmp)
        (tmp / "dist").mkdir()
        away = tmp / "elsewhere"
        away.mkdir()
        print("check_wheel: build, install into a fresh venv, run from another folder")
        wheel = build_wheel(source_copy(tmp / "src"), tmp / "dist")
        check_contents(wheel)
        venv = tmp / "venv"
        run([sys.executable, "-m", "venv", "--system-site-packages", venv], cwd=tmp)
        py, cli = venv / "bin" / "python", venv / "bin" / "yarn-env"
        run([py, "-m", "pip", "install", "-q", "--no-deps", "--ignore-installed", "--no-index", wheel], cwd=tmp)
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        env["MPLBACKEND"] = "Agg"

        info = json.loads(run([py, "-c", CHECK_ENV], cwd=away, env=env).stdout.splitlines()[-1])
        site = (venv / "lib").resolve()
        if not Path(info["file"]).resolve().is_relative_to(site):
            sys.exit(f"check_wheel: the venv imported yarn_env from {info['file']}, not from the wheel in {site}")
        if not Path(info["scene_source"]).resolve().is_relative_to(site):
            sys.exit(f"check_wheel: the default scene came from {info['scene_source']}, not the wheel")
        repo_scenes = sorted(p.stem for p in (ROOT / "scenes").glob("*.toml"))
        if info["scenes"] != repo_scenes:
            sys.exit(f"check_wheel: bundled scenes {info['scenes']}, the repository has {repo_scenes}")
        if info["version"] != info["dist_version"]:
            sys.exit(f"check_wheel: yarn_env.__version__ {info['version']} != metadata {info['dist_version']}")
        if not info["max_episode_steps"] == info["env_steps"] == 40:
            sys.exit(f"check_wheel: spec.max_episode_steps {info['max_episode_steps']}, the env's own "
                     f"{info['env_steps']}, expected 40 (0.4 s / 0.01 s)")
        print(f"  gym.make from {info['file']}: scenes {info['scenes']}, max_episode_steps 40")

        out = run([cli, "--version"], cwd=away, env=env).stdout.strip()
        if out != f"yarn-env {info['version']}":
            sys.exit(f"check_wheel: yarn-env --version printed {out!r}")
        res = json.loads(run([cli, "simulate", "paper_drop", "--json"], cwd=away, env=env).stdout)
        if res["scene"] != "paper_drop" or res["steps"] < 600 or len(res["snapshots"]) != 6:
            sys.exit(f"check_wheel: simulate paper_drop gave scene {res['scene']}, {res['steps']} steps, "
                     f"{len(res['snapshots'])} snapshots (expected paper_drop, >= 600 steps, 6 snapshots)")
        err = run([cli, "simulate", "no_such_scene"], cwd=away, env=env, expect=2).stderr.splitlines()
        if len(err) != 1 or not all(name in err[0] for name in repo_scenes):
            sys.exit(f"check_wheel: an unknown scene name printed {err}, expected one line listing {repo_scenes}")
        print(f"  yarn-env simulate paper_drop --json: {res['steps']} steps; an unknown name: {err[0]}")
        shipped = (ROOT / "yarn_env" / "policies" / "trained" / "policy.npz").is_file()
        proc = run([py, "-c", REPLAY_WITHOUT_AGENTS, "trained"], cwd=away, env=env,
                   expect=None if shipped else 2)
        if shipped and proc.returncode not in (0, 1):
            sys.exit(f"check_wheel: replay of the shipped agent failed: {proc.stderr[-3000:]}")
        if not shipped and "no shipped trained agent in this installation" not in proc.stderr:
            sys.exit(f"check_wheel: --agent trained without a shipped agent printed {proc.stderr!r}")
        print(f"  replay paper_piecing --agent trained: "
              + (f"ran ({json.loads(proc.stdout)['steps']} steps)" if shipped else "none shipped, a clear error"))
        rep = json.loads(run([py, "-c", REPLAY_WITHOUT_AGENTS, "table3"], cwd=away, env=env).stdout)
        if not rep["success"]:
            sys.exit(f"check_wheel: replay of table3 without agents did not hook the yarn: {rep}")
        print(f"  replay paper_piecing --agent table3 with agents unimportable: success, "
              f"{rep['steps']} steps")
        lines = run([py, "-m", "yarn_env.scenes.place_hook", "paper_piecing"], cwd=away, env=env).stdout.split("\n")
        if [ln.split(" = ")[0] for ln in lines if ln] != ["position", "normal", "arm_direction"]:
            sys.exit(f"check_wheel: python -m yarn_env.scenes.place_hook printed {lines}")
        print(f"  python -m yarn_env.scenes.place_hook paper_piecing: {lines[0]}")

        run([py, "-c", NO_TORCH_AT_IMPORT], cwd=away, env=env)
        print("  import yarn_env and the yarn-env parser: no torch, no stable-baselines3")
        check_train_and_evaluate(cli, away, tmp / "run", site, env)
    print(f"check_wheel: all checks passed ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
