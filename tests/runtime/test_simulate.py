"""The run loop (:mod:`yarn_env.runtime.simulate`): the gripper ramp rule, also for the first phase,
and each command given at its time."""
from __future__ import annotations

import pytest

from tests.helpers import PIECING


# ----------------------------------------------------------------------------
# the gripper ramp rule, also for the first phase
# ----------------------------------------------------------------------------

def _gripper_displacement(overrides):
    import numpy as np

    from yarn_env.physics.model import build_model
    from yarn_env.scene import load_scene
    from yarn_env.runtime.simulate import simulate
    scene = load_scene(PIECING, overrides)
    model = build_model(scene)
    traj = simulate(scene, model=model, record=True)
    return scene, traj.q[-1][model.drive] - model.q0[model.drive]


@pytest.mark.parametrize("schedule, ramp, expected", [
    # docs/model.md's rule: the end of each phase is where the sharp schedule is, less the first
    # phase's lag v1 ramp / 2. Sharp: 1 m/s for 10 ms = 10 mm; lag 1 * 0.01 / 2 = 5 mm.
    ("[{velocity=[1,0,0],duration=0.01},{velocity=[0,0,0],duration=0.04}]", 0.01, [0.005, 0, 0]),
    # phases longer than 1.5 ramps (no overlap): 10 mm + 20 mm - 2.5 mm
    ("[{velocity=[1,0,0],duration=0.01},{velocity=[2,0,0],duration=0.01},"
     "{velocity=[0,0,0],duration=0.01}]", 0.005, [0.0275, 0, 0]),
])
def test_ramped_gripper_ends_where_the_rule_says(schedule, ramp, expected):
    import numpy as np
    total = 0.05 if "0.04" in schedule else 0.03
    _, d = _gripper_displacement([f"gripper.ramp={ramp}", f"gripper.schedule={schedule}",
                                  f"run.t_end={total}", f"run.report_times=[{total}]"])
    assert np.allclose(d, expected, rtol=0.0, atol=1e-12)


def test_ramped_velocity_is_the_sharp_one_averaged_over_the_ramp():
    """Overlapping ramps add: the velocity is the sharp schedule's, averaged over a
    window of ``ramp`` seconds (shifted by ``ramp / 2`` for the first change)."""
    import numpy as np

    from yarn_env.scene import load_scene
    scene = load_scene(PIECING, ["gripper.ramp=0.01", "gripper.schedule=[{velocity=[1,0,0],"
                                 "duration=0.01},{velocity=[0,0,0],duration=0.04}]"])
    cmds = scene.gripper.commands()
    # piecewise constant accelerations: 100 m/s^2 on [0, 5 ms], 0 on [5, 10 ms], -100 on [10, 15 ms]
    assert [round(t, 12) for t, _, _ in cmds][:3] == [0.0, 0.005, 0.01]
    assert [float(v[0]) for _, v, _ in cmds][:3] == pytest.approx([0.5, 0.5, 0.0], abs=1e-12)


def test_run_commands_gives_each_command_at_its_time():
    """The run loop (``simulate.run_commands``, which ``drive_to`` and
    ``scenes/place_hook.py`` use) stops at every command time, stop and ``t_end``, and
    gives each command there: the gripper moves 1 m/s x 10 ms along x, then 2 m/s x 10 ms
    along y, then stands; a command at ``t_end`` is not given."""
    import numpy as np

    from yarn_env.physics.model import build_model
    from yarn_env.scene import load_scene
    from yarn_env.runtime.simulate import run_commands
    from yarn_env.solvers import make_integrator
    scene = load_scene(PIECING)
    model, integ = build_model(scene), make_integrator(scene.solver)
    state = model.initial_state()
    integ.prepare(model, state)
    commands = [(0.0, (1.0, 0.0, 0.0), 0.0), (0.01, (0.0, 2.0, 0.0), 0.0),
                (0.02, (0.0, 0.0, 0.0), 0.0), (0.025, (5.0, 0.0, 0.0), 0.0)]
    events = []
    run_commands(model, integ, state, commands, 0.025, on_event=lambda s: events.append(s.t),
                 stops=[0.005])
    assert events == [0.005, 0.01, 0.02, 0.025]
    d = state.q[model.drive] - model.q0[model.drive]
    assert np.allclose(d, [0.01, 0.02, 0.0], rtol=0.0, atol=1e-12)
    assert np.all(state.v[model.drive] == 0.0)
