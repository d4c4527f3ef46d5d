"""Hyperparameter files for :mod:`yarn_env.training.train`, in rl-zoo3's layout.

A file (YAML ``.yml`` / ``.yaml`` or TOML ``.toml``) has one top-level key
per environment id; under it::

    yarn_env/YarnPiecing-v0:
      n_timesteps: !!float 2e4      # --steps
      policy: MlpPolicy
      normalize: true               # or "dict(norm_obs=True, norm_reward=False)"
      n_envs: 2                     # --n-envs
      n_steps: 256                  # any keyword of the algorithm's constructor
      gamma: 0.98
      policy_kwargs: "dict(net_arch=[64, 64])"

``normalize`` wraps the training environment in ``VecNormalize`` (a string or
table gives its keywords; without a ``gamma`` there, its return discount is
the algorithm's, as in rl-zoo3, which replaces a given one too).
``policy_kwargs`` is a string as in rl-zoo3, read here without ``eval``:
literals, ``dict(...)`` and ``nn.<Module>`` (``torch.nn`` classes) only.
``learning_rate`` / ``clip_range`` may be ``"lin_<x>"``: decays linearly from
``x`` to 0. The shipped files are ``yarn_env/training/hyperparams/ppo.yml`` and
``sac.yml``; the same files drive ``rl_zoo3 train -conf FILE``.
"""
from __future__ import annotations

import ast
import difflib
import inspect
from dataclasses import dataclass, field
from pathlib import Path

#: folder of the shipped hyperparameter files (``<algo>.yml``)
HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
#: keys that are not algorithm keywords
META_KEYS = ("n_timesteps", "policy", "normalize", "n_envs")
#: rl-zoo3 keys that training does not read (its own flags cover them)
ZOO_ONLY = ("env_wrapper", "vec_env_wrapper", "frame_stack", "callback", "monitor_kwargs", "env_kwargs",
            "replay_buffer_class", "replay_buffer_kwargs", "eval_env_kwargs")
#: algorithm keywords that training sets itself
RESERVED = ("env", "seed", "verbose", "tensorboard_log", "_init_setup_model", "device")
#: keywords that take rl-zoo3's "lin_<x>" schedules
SCHEDULED = ("learning_rate", "clip_range")


@dataclass
class Hyperparams:
    """The resolved hyperparameters of one run.

    Attributes
    ----------
    source : str, the file they were read from
    n_timesteps, n_envs : int
    policy : str, e.g. ``"MlpPolicy"``
    normalize : dict or None, ``VecNormalize`` keywords (None: no normalization)
    kwargs : dict, the algorithm's keywords as written (schedules as strings)
    policy_kwargs : dict, parsed (``activation_fn`` a ``torch.nn`` class)
    policy_kwargs_text : str or None, the string of the file
    """

    source: str
    n_timesteps: int
    policy: str
    normalize: dict | None
    n_envs: int
    kwargs: dict = field(default_factory=dict)
    policy_kwargs: dict = field(default_factory=dict)
    policy_kwargs_text: str | None = None

    def algo_kwargs(self) -> dict:
        """The algorithm's constructor keywords (schedules made callables)."""
        out = {k: _schedule(v) if k in SCHEDULED else v for k, v in self.kwargs.items()}
        out["policy_kwargs"] = dict(self.policy_kwargs)
        return out

    def record(self) -> dict:
        """A JSON-ready record for ``config.json``."""
        return {"file": self.source, "n_timesteps": self.n_timesteps, "policy": self.policy,
                "normalize": self.normalize, "n_envs": self.n_envs, "kwargs": dict(self.kwargs),
                "policy_kwargs": self.policy_kwargs_text}


def default_file(algo: str) -> Path:
    """The shipped file of ``algo`` (``yarn_env/training/hyperparams/<algo>.yml``)."""
    return HYPERPARAMS_DIR / f"{algo}.yml"


def read_file(path) -> dict:
    """The top-level table of a YAML or TOML hyperparameter file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"--hyperparams {path}: no such file")
    if path.suffix not in (".yml", ".yaml", ".toml"):
        raise ValueError(f"--hyperparams {path}: expected a .yml, .yaml or .toml file")
    text = path.read_text()
    import tomllib

    from yarn_env.extras import require
    yaml = require("yaml", "rl", "a hyperparameter file", package="pyyaml")
    try:
        data = tomllib.loads(text) if path.suffix == ".toml" else yaml.safe_load(text)
    except (tomllib.TOMLDecodeError, yaml.YAMLError) as exc:
        raise ValueError(f"--hyperparams {path}: not readable ({' '.join(str(exc).split())})") from None
    if not isinstance(data, dict):
        raise ValueError(f"--hyperparams {path}: expected a table with one key per environment id")
    return data


def parse_override(item: str) -> tuple[str, object]:
    """``KEY=VALUE`` (``--hp``) with the value in YAML syntax: ``batch_size=32``."""
    from yarn_env.extras import require
    yaml = require("yaml", "rl", "--hp", package="pyyaml")
    if "=" not in item or not item.split("=", 1)[0].strip():
        raise ValueError(f"--hp {item!r}: expected KEY=VALUE, e.g. batch_size=32")
    key, value = (s.strip() for s in item.split("=", 1))
    try:
        return key, yaml.safe_load(value)
    except yaml.YAMLError as exc:
        raise ValueError(f"--hp {item!r}: value not readable ({exc})") from None


def load_hyperparams(algo: str, env_id: str, path=None, overrides: dict | None = None) -> Hyperparams:
    """Read ``path`` (default :func:`default_file`), take the ``env_id`` entry,
    apply ``overrides`` (CLI values, None ones ignored) and validate it all
    against ``algo``'s constructor. ``ValueError`` names the file, key and value."""
    path = Path(path) if path is not None else default_file(algo)
    data = read_file(path)
    if env_id not in data:
        raise ValueError(f"--hyperparams {path}: no entry for {env_id!r} (it has {sorted(data)})")
    hp = data[env_id]
    if not isinstance(hp, dict):
        raise ValueError(f"--hyperparams {path}: {env_id} = {hp!r}: expected a table")
    hp = {**hp, **{k: v for k, v in (overrides or {}).items() if v is not None}}
    where = f"{path}: {env_id}."
    cls = algo_class(algo)
    allowed = [p for p in inspect.signature(cls.__init__).parameters if p not in ("self", "policy", *RESERVED)]
    for key in hp:
        if key in META_KEYS or key in allowed:
            continue
        if key in ZOO_ONLY:
            raise ValueError(f"{where}{key}: an rl-zoo3 key that agents.train does not read "
                             "(use its flags: --scene, --set, --observe-hook, --observe-time)")
        if key in RESERVED:
            raise ValueError(f"{where}{key}: set by agents.train itself (--seed, --verbose, --tensorboard)")
        close = difflib.get_close_matches(key, [*META_KEYS, *allowed], n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"{where}{key} = {hp[key]!r}: not a {algo.upper()} keyword nor one of "
                         f"{list(META_KEYS)}{hint}")
    n_timesteps = _positive_int(hp.get("n_timesteps"), where + "n_timesteps")
    n_envs = _positive_int(hp.get("n_envs", 1), where + "n_envs")
    policy = hp.get("policy", "MlpPolicy")
    if policy not in cls.policy_aliases:
        raise ValueError(f"{where}policy = {policy!r}: expected one of {sorted(cls.policy_aliases)}")
    text = hp.get("policy_kwargs")
    if isinstance(text, dict):
        policy_kwargs, text = dict(text), repr(text)
    else:
        policy_kwargs = parse_kwargs_text(text, where + "policy_kwargs") if text is not None else {}
    kwargs = {k: v for k, v in hp.items() if k not in META_KEYS and k != "policy_kwargs"}
    params = inspect.signature(cls.__init__).parameters
    for key, value in kwargs.items():
        if key in SCHEDULED:
            _schedule(value, where + key)
        else:
            kwargs[key] = _check_type(value, params[key].default, where + key)
    return Hyperparams(source=str(path), n_timesteps=n_timesteps, policy=policy,
                       normalize=_normalize(hp.get("normalize", False), where + "normalize"),
                       n_envs=n_envs, kwargs=kwargs, policy_kwargs=policy_kwargs, policy_kwargs_text=text)


def algo_class(algo: str):
    """The stable-baselines3 class of ``"ppo"`` / ``"sac"``."""
    from stable_baselines3 import PPO, SAC
    return {"ppo": PPO, "sac": SAC}[algo]


def parse_kwargs_text(text, where: str) -> dict:
    """A ``policy_kwargs`` / ``normalize`` string: ``dict(a=1, b=[2, 3])`` or
    ``{"a": 1}``, with ``nn.Tanh``-style ``torch.nn`` classes; no ``eval``."""
    if not isinstance(text, str):
        raise ValueError(f"{where} = {text!r}: expected a string like \"dict(net_arch=[64, 64])\"")
    try:
        value = _literal(ast.parse(text, mode="eval").body)
    except (SyntaxError, ValueError) as exc:
        raise ValueError(f"{where} = {text!r}: {exc}; expected literals, dict(...) and nn.<Module>") from None
    if not isinstance(value, dict):
        raise ValueError(f"{where} = {text!r}: expected a dict")
    return value


def jsonable(kwargs: dict) -> dict:
    """``kwargs`` with ``torch.nn`` classes written as ``"torch.nn.Tanh"``."""
    def conv(v):
        if isinstance(v, type):
            return f"{v.__module__.split('.modules')[0]}.{v.__name__}"
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [conv(x) for x in v]
        return v
    return conv(dict(kwargs))


def _literal(node):
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict":
        if node.args or any(k.arg is None for k in node.keywords):
            raise ValueError("dict(...) takes keywords only")
        return {k.arg: _literal(k.value) for k in node.keywords}
    if isinstance(node, ast.Dict):
        return {_literal(k): _literal(v) for k, v in zip(node.keys, node.values)}
    if isinstance(node, (ast.List, ast.Tuple)):
        items = [_literal(x) for x in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        value = _literal(node.operand)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return -value if isinstance(node.op, ast.USub) else value
    if isinstance(node, ast.Attribute) and _dotted(node.value) in ("nn", "th.nn", "torch.nn"):
        import torch.nn
        cls = getattr(torch.nn, node.attr, None)
        if isinstance(cls, type) and issubclass(cls, torch.nn.Module):
            return cls
        raise ValueError(f"nn.{node.attr} is not a torch.nn module")
    raise ValueError(f"{ast.unparse(node)!r} is not allowed")


def _dotted(node) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return None if head is None else f"{head}.{node.attr}"
    return None


def _positive_int(value, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 1 or value != int(value):
        raise ValueError(f"{where} = {value!r}: expected a positive whole number")
    return int(value)


def _check_type(value, default, where: str):
    """``value`` of a keyword whose default is a number or a bool: the same
    kind (a whole float for an integer one, ``2e4``, made an int); other
    keywords (and SAC's ``train_freq = [1, "episode"]``) as given."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ValueError(f"{where} = {value!r}: expected true or false")
    elif isinstance(default, (int, float)) and not isinstance(value, (list, tuple)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where} = {value!r}: expected a number (default {default!r})")
        if isinstance(default, int):
            if value != int(value):
                raise ValueError(f"{where} = {value!r}: expected a whole number (default {default!r})")
            return int(value)
    return value


def _normalize(value, where: str) -> dict | None:
    if value is False or value is None:
        return None
    if value is True:
        return {}
    if isinstance(value, str):
        value = parse_kwargs_text(value, where)
    if not isinstance(value, dict):
        raise ValueError(f"{where} = {value!r}: expected true, false or VecNormalize keywords")
    from stable_baselines3.common.vec_env import VecNormalize
    allowed = [p for p in inspect.signature(VecNormalize.__init__).parameters if p not in ("self", "venv")]
    for key in value:
        if key not in allowed:
            raise ValueError(f"{where}: {key!r} is not a VecNormalize keyword (one of {allowed})")
    return dict(value)


def _schedule(value, where: str = "schedule"):
    """A number, or ``"lin_<x>"``: ``progress_remaining * x`` (rl-zoo3)."""
    if isinstance(value, str):
        if not value.startswith("lin_"):
            raise ValueError(f"{where} = {value!r}: expected a number or 'lin_<number>'")
        try:
            start = float(value[4:])
        except ValueError:
            raise ValueError(f"{where} = {value!r}: expected a number or 'lin_<number>'") from None
        return _Linear(start)
    return value


class _Linear:
    """``progress_remaining * start`` (picklable, unlike a lambda)."""

    def __init__(self, start: float):
        self.start = float(start)

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.start
