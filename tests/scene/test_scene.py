"""Scene validation: every bad value fails at load time naming the field, the
value and what is allowed; random input never escapes as another exception."""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from yarn_env.errors import SceneError, SimulationError
from yarn_env.scene import apply_overrides, load_scene, parse_override, parse_scene
from yarn_env.runtime.simulate import simulate

from tests.conftest import POLYESTER
from tests.helpers import DROP

SCENES = Path(__file__).resolve().parents[2] / "scenes"


def base() -> dict:
    """A valid two-element scene: Table 1 yarn, gravity, gripper pulling, 3 steps;
    the optional values written out at their defaults (so that they can be varied)."""
    return {"yarn": {**POLYESTER, "E_T": POLYESTER["E_L"], "nu_LT": 0.0, "nu_TT": 0.0,
                     "G_LT": POLYESTER["E_L"] / 2, "start": [0.0, 0.0, 0.0],
                     "direction": [1.0, 0.0, 0.0]},
            "model": {"elements": 2, "formulation": "ecm", "axial_points": 3},
            "effects": {"gravity": {"g": [0.0, 0.0, -9.81]}},
            "ends": {"start": "free", "end": "gripper"},
            "gripper": {"schedule": [{"velocity": [0.1, 0.0, 0.0], "duration": 0.01}],
                        "ramp": 0.0, "v_max": 5.0, "clamp": True},
            "solver": {"integrator": "generalized-alpha", "dt": 1e-3, "rho_inf": 0.8,
                       "newton_tol": 1e-8, "newton_max_iter": 25},
            "run": {"t_end": 0.003}, "static": {"tol": 1e-10}}


def with_value(path: tuple[str, ...], value) -> dict:
    data = base()
    node = data
    for key in path[:-1]:
        node = node.setdefault(key, {})
    node[path[-1]] = value
    return data


def scene_error(data) -> SceneError:
    with pytest.raises(SceneError) as info:
        parse_scene(data)
    return info.value


def test_the_base_scene_is_valid():
    parse_scene(base())


@pytest.mark.parametrize("name", sorted(p.name for p in SCENES.glob("*.toml")))
def test_bundled_scenes_load(name):
    load_scene(SCENES / name)


# (path, value, field named, fragment of what is allowed)
BAD = [
    (("yarn", "length"), -0.32, "yarn.length", "(0, 20] m"),
    (("yarn", "length"), 0, "yarn.length", "(0, 20] m"),
    (("model", "elements"), 0, "model.elements", "an integer in [1, 512]"),
    (("model", "elements"), 4.0, "model.elements", "an integer"),
    (("model", "elements"), "8", "model.elements", "an integer"),
    (("effects", "magnetism"), {}, "effects.magnetism", "one of contact, drag, gravity, viscosity"),
    (("effects", "viscosity"), {"eta": 3.7e8, "model": "maxwell"}, "effects.viscosity.model",
     "'continuum', 'axial', 'relaxation'"),
    (("yarn", "lenght"), 0.32, "yarn.lenght", "did you mean 'length'?"),
    (("solver", "dtt"), 1e-3, "solver.dtt", "did you mean 'dt'?"),
    (("materials",), {"E": 1e8}, "materials", "one of bodies, description, effects"),
    # unit slips of 1e3: mm for m, tex (g/km) for kg/m
    (("yarn", "length"), 320, "yarn.length", "looks like millimetres"),
    (("yarn", "diameter"), 0.92, "yarn.diameter", "looks like millimetres"),
    (("yarn", "linear_density"), 614.2, "yarn.linear_density", "looks like tex"),
    (("yarn", "E_L"), 1.03e17, "yarn.E_L", "moduli are in Pa"),
    # wrong types
    (("yarn", "E_L"), "1.03e8", "yarn.E_L", "a number [Pa]"),
    (("yarn", "diameter"), True, "yarn.diameter", "a number [m]"),
    (("yarn", "start"), [0.0, 0.0], "yarn.start", "a list of 3 finite numbers [m]"),
    (("yarn",), "polyester", "yarn", "a table"),
    (("ends", "start"), "welded", "ends.start", "'free', 'pinned', 'clamped', 'gripper'"),
    (("ends", "end"), ["gripper"], "ends.end", "'free', 'pinned', 'clamped', 'gripper'"),
    (("gripper", "schedule"), "fast", "gripper.schedule", "a list of tables"),
    (("gripper", "schedule"), [{"velocity": [1.0, 0.0, 0.0]}], "gripper.schedule[0].duration", "a number [s]"),
    (("solver", "preset"), "quick", "solver.preset", "'fast', 'balanced', 'accurate'"),
    (("solver", "preset"), ["fast"], "solver.preset", "'fast', 'balanced', 'accurate'"),
    (("hook",), 5, "hook", "a table"),
    (("run", "report_times"), [0.1, 0.05], "run.report_times", "within [0, t_end"),
    # not finite, or beyond any float
    (("yarn", "length"), math.nan, "yarn.length", "a finite number"),
    (("solver", "dt"), math.inf, "solver.dt", "a finite number"),
    (("yarn", "E_L"), 10**400, "yarn.E_L", "a finite number"),
    (("yarn", "start"), [10**400, 0, 0], "yarn.start", "finite numbers"),
    (("run", "report_times"), [10**400], "run.report_times", "finite times"),
    (("effects", "gravity"), {"g": [0.0, 0.0, math.nan]}, "effects.gravity.g", "finite numbers"),
    # consistency between sections
    (("ends", "end"), "clamped", "gripper.schedule", "an end of kind 'gripper'"),
    (("gripper", "ramp"), 0.05, "gripper.ramp", "no longer than the shortest phase"),
]


@pytest.mark.parametrize("path, value, field, allowed", BAD,
                         ids=[f"{'.'.join(p)}={v!r}"[:40] for p, v, _, _ in BAD])
def test_bad_value_names_field_value_and_what_is_allowed(path, value, field, allowed):
    err = scene_error(with_value(path, value))
    assert isinstance(err, ValueError)
    assert err.field == field
    text = str(err)
    assert text.startswith(f"{field} = ")
    assert allowed in text, text
    assert "\n" not in text
    if err.field == ".".join(path) and "<unknown key>" not in text:
        shown = text[len(field) + 3:].split(": expected")[0]
        numeric = isinstance(value, (int, float)) and not isinstance(value, bool) and abs(value) < 1e300
        assert shown in {repr(value)} | ({repr(float(value))} if numeric else set()), shown


def test_diameter_larger_than_an_element():
    data = with_value(("model", "elements"), 512)      # l = 0.625 mm < d = 0.92 mm
    err = scene_error(data)
    assert err.field == "yarn.diameter" and err.value == POLYESTER["diameter"]
    assert "smaller than the element length" in str(err) and "0.000625" in str(err)


def test_missing_required_value():
    data = base()
    del data["yarn"]["length"]
    err = scene_error(data)
    assert err.field == "yarn.length" and err.value == "<missing>"
    data = base()
    del data["yarn"]
    assert scene_error(data).field == "yarn"


def test_poisson_ratios_must_give_a_valid_law():
    """nu_LT = 0.8, nu_TT = 0.5: 1 - nu_TT - 2 nu_LT^2 E_T / E_L < 0, no strain energy."""
    data = base()
    data["yarn"].update(nu_LT=0.8, nu_TT=0.5)
    err = scene_error(data)
    assert err.field == "yarn.nu_LT" and err.value == 0.8 and "positive definite" in str(err)


# ----------------------------------------------------------------------------
# files and --set overrides
# ----------------------------------------------------------------------------

def test_missing_scene_file(tmp_path):
    with pytest.raises(SceneError) as info:
        load_scene(tmp_path / "nope.toml")
    assert info.value.field == "scene" and "nope.toml" in str(info.value)
    assert "an existing TOML scene file" in str(info.value)


def test_a_folder_is_not_a_scene_file(tmp_path):
    with pytest.raises(SceneError) as info:
        load_scene(tmp_path)
    assert info.value.field == "scene"


@pytest.mark.parametrize("content, allowed", [
    (b"[yarn]\nlength = \n", "a valid TOML file"),
    (b"[yarn\n", "a valid TOML file"),
    (b"\xff\xfe\x00[yarn]", "UTF-8"),
])
def test_unreadable_scene_file(tmp_path, content, allowed):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert info.value.field == "scene" and allowed in str(info.value)


def test_a_bad_value_in_a_file_names_the_field(tmp_path):
    path = tmp_path / "slip.toml"
    path.write_text("[yarn]\nlength = 320\ndiameter = 0.00092\nlinear_density = 6.142e-4\nE_L = 1.03e8\n")
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert info.value.field == "yarn.length" and "millimetres" in str(info.value)


@pytest.mark.parametrize("override, field, allowed", [
    ("model.elements=abc", "--set model.elements", "a TOML value"),
    ("model.elements=[1,", "--set model.elements", "a TOML value"),
    ("yarn.length=0.32\nyarn = 3", "--set yarn.length", "one value only"),
    ("model.elements", "--set", "section.key=value"),
    ("yarn=5", "--set", "section.key=value"),
    ("material.E=1e8", "material", "one of bodies, description, effects"),
])
def test_bad_override(override, field, allowed):
    with pytest.raises(SceneError) as info:
        apply_overrides(base(), [override])
    assert info.value.field == field and allowed in str(info.value)


@pytest.mark.parametrize("override, field", [
    ("yarn.length=-1", "yarn.length"),
    ("model.elements=0", "model.elements"),
    ('yarn.length="0.32"', "yarn.length"),
    ("yarn.diameter=0.92", "yarn.diameter"),
    ("effects.magnetism=true", "effects.magnetism"),
    ("model.element=8", "model.element"),
    ("model.elements=1e400", "model.elements"),
])
def test_override_values_are_validated_like_file_values(override, field):
    with pytest.raises(SceneError) as info:
        load_scene(SCENES / "paper_drop.toml", [override])
    assert info.value.field == field


def test_lobatto_needs_three_axial_points():
    """The nodal-section form samples the shear between the nodes: 2 points are refused."""
    data = with_value(("model", "formulation"), "lobatto")
    data["model"]["axial_points"] = 2
    err = scene_error(data)
    assert err.field == "model.axial_points" and "'nodal' for 2" in str(err)
    del data["model"]["formulation"], data["model"]["axial_points"]
    assert parse_scene(data).model.formulation == "tied"    # the default


def test_tied_needs_three_fibre_points():
    """"tied" with the fibre strain at 2 points: a free element has 7 zero-energy modes
    (measured; 6 rigid ones with 3 or more), so 2 are refused."""
    data = with_value(("model", "formulation"), "tied")
    data["model"]["axial_points"] = 2
    err = scene_error(data)
    assert err.field == "model.axial_points" and "zero-energy mode" in str(err)
    data["model"]["axial_points"] = 3
    assert parse_scene(data).model.axial_points == 3


def test_valid_override_is_applied():
    keys, value = parse_override(" model.elements = 16 ")
    assert keys == ["model", "elements"] and value == 16
    assert load_scene(SCENES / "paper_drop.toml", ["model.elements=16"]).model.elements == 16


# ----------------------------------------------------------------------------
# property: random input is a SceneError or a valid (short) run
# ----------------------------------------------------------------------------

FIELDS = [
    ("yarn", "length"), ("yarn", "diameter"), ("yarn", "linear_density"), ("yarn", "E_L"),
    ("yarn", "E_T"), ("yarn", "nu_LT"), ("yarn", "nu_TT"), ("yarn", "G_LT"), ("yarn", "start"),
    ("yarn", "direction"), ("model", "elements"), ("model", "formulation"),
    ("model", "axial_points"), ("effects", "gravity"), ("effects", "viscosity"),
    ("effects", "drag"), ("ends", "start"), ("ends", "end"), ("gripper", "schedule"),
    ("gripper", "ramp"), ("gripper", "v_max"), ("gripper", "clamp"), ("solver", "integrator"),
    ("solver", "dt"), ("solver", "rho_inf"), ("solver", "newton_tol"),
    ("solver", "newton_max_iter"), ("solver", "preset"), ("run", "t_end"),
    ("run", "report_times"), ("static", "tol"), ("yarn",), ("effects",), ("hook",), ("bogus",),
]
WORDS = ["free", "pinned", "clamped", "gripper", "tied", "nodal", "lobatto", "ecm", "continuum", "axial", "relaxation",
         "paper", "crossflow", "rk45", "generalized-alpha", "fast", "balanced", "accurate"]

scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(),
    st.sampled_from([10**400, -10**400, 0, 1, -1]),
    st.booleans(),
    st.text(max_size=8),
    st.sampled_from(WORDS),
    st.none(),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.sampled_from(["g", "eta", "model", "velocity", "duration", "C_r",
                                         "wind", "x"]), inner, max_size=3)),
    max_leaves=6)
plausible_effects = st.fixed_dictionaries({}, optional={
    "viscosity": st.fixed_dictionaries({"eta": st.floats(0, 1e10),
                                        "model": st.sampled_from(["continuum", "axial", "relaxation"])}),
    "drag": st.fixed_dictionaries({"model": st.sampled_from(["paper", "crossflow"])}),
})


FACTORS = [0.5, 2.0, 0.1, 10.0, 1e-3, 1e3, -1.0, 0.0]


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


@st.composite
def mutated_scenes(draw):
    """The base scene with one (or two) entries replaced: by a random value of any
    type (NaN, inf, huge ints, strings, nested lists and tables), by one of the
    scene's words, or by the base value (a number or a list of numbers) times a
    factor (0.001 to 1000, -1 or 0; or near 1), so that about a third of the
    scenes stay valid and get run."""
    data = base()
    n = draw(st.sampled_from([1, 1, 2]))
    for path in draw(st.lists(st.sampled_from(FIELDS), min_size=n, max_size=n, unique=True)):
        node = data
        for key in path[:-1]:
            if not isinstance(node.get(key), dict):
                node[key] = {}
            node = node[key]
        old = node.get(path[-1])
        how = draw(st.sampled_from(["near", "any", "scale", "word", "near"]))
        factors = (st.sampled_from(FACTORS) if how == "scale"
                   else st.floats(0.5, 2.0))
        if path == ("effects",) and how != "any":
            new = {**data["effects"], **draw(plausible_effects)}
        elif how in ("scale", "near") and _is_number(old):
            new = old * draw(factors)
            new = int(new) if isinstance(old, int) else new
        elif how in ("scale", "near") and isinstance(old, list) and all(_is_number(x) for x in old):
            new = [x * draw(factors) for x in old]
        elif how == "word":
            new = draw(st.sampled_from(WORDS))
        else:
            new = draw(values)
        node[path[-1]] = new
    return data


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_scenes())
def test_random_scenes_give_scene_errors_or_valid_runs(data):
    """The outcome is a :class:`SceneError` (a ValueError naming its field), or a
    very short run (3 implicit steps, or 1e-8 s of RK45, on at most 16 elements)
    that ends finite or with a typed :class:`SimulationError`; never another exception."""
    try:
        scene = parse_scene(copy.deepcopy(data))
    except SceneError as err:
        assert isinstance(err, ValueError) and isinstance(err.field, str) and err.field
        assert str(err).startswith(err.field)
        return
    if scene.model.elements > 16:
        return
    t_end = 1e-8 if scene.solver.integrator == "rk45" else 3 * scene.solver.dt
    try:
        traj = simulate(scene, t_end=min(scene.run.t_end, t_end))
    except (SimulationError, SceneError):
        return
    assert np.all(np.isfinite(traj.q)) and np.all(np.isfinite(traj.v))


# ----------------------------------------------------------------------------
# smaller scene checks
# ----------------------------------------------------------------------------

def test_millimetre_hint_only_for_values_that_could_be_millimetres():
    from yarn_env.errors import SceneError
    from yarn_env.scene import load_scene
    with pytest.raises(SceneError) as info:
        load_scene(DROP, ["yarn.length=1e21"])
    assert "millimetres" not in str(info.value) and "(0, 20] m" in str(info.value)
    with pytest.raises(SceneError, match="millimetres"):
        load_scene(DROP, ["yarn.length=320"])


@pytest.mark.parametrize("override, field", [
    ("name.x=1", "name"), ("description.a.b=2", "description"),
    ("yarn.length.mm=320", "yarn.length"),
])
def test_set_into_a_value_that_is_not_a_table(override, field):
    from yarn_env.errors import SceneError
    from yarn_env.scene import load_scene
    with pytest.raises(SceneError) as info:
        load_scene(DROP, [override])
    assert info.value.field == field and "not a table" in str(info.value)


def test_name_must_be_a_string():
    from yarn_env.errors import SceneError
    with pytest.raises(SceneError, match="name = 3: expected a string"):
        _load_with_top(DROP, "name", 3)


def _load_with_top(path, key, value):
    import tomllib

    from yarn_env.scene import parse_scene
    data = tomllib.loads(Path(path).read_text())
    data[key] = value
    return parse_scene(data)


def test_one_override_as_a_string_is_one_override():
    """``overrides="model.elements=4"`` is that override, not its characters."""
    from yarn_env.scene import load_scene
    assert load_scene("paper_drop", "model.elements=4").model.elements == 4
    assert load_scene("paper_drop", ["model.elements=4"]).model.elements == 4
