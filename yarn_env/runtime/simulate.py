"""Run a scene in time: gripper schedule events, report times, trajectory.

The loop a reader can follow::

    model = build_model(scene)
    state = model.initial_state()
    for each event time (gripper phase change or report time):
        integrator.advance(model, state, t_event)
        apply the new gripper velocity / record a snapshot
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import warmup
from .compile_clock import CompileClock
from ..interrupt import Interrupted
from ..solvers import make_integrator
from ..physics.budget import EnergyBudget, gripper_force, momentum
from ..physics.terms.contact import contact_term
from ..physics.model import Model, State, build_model
from ..scene import Scene
from .validity import ValidityMonitor


@dataclass
class Trajectory:
    """Result of a run.

    Attributes
    ----------
    times : (n_steps + 1,) [s] every accepted step
    q, v : (n_steps + 1, n_dof) coordinates and velocities at those times
    report_times : (n_reports,) [s]
    snapshots : (n_reports, n_nodes, 3) [m] node positions at the report times
    steps, rejected : int
    wall_time_s : float [s]
        The run's own time: from the start of the time loop to its end, less the time numba
        spent compiling (or loading from its cache) kernels in between.
    compile_time_s : float [s]
        The time numba spent compiling or loading kernels during :func:`simulate`
        (:class:`~yarn_env.runtime.compile_clock.CompileClock`): tens of seconds for a scene's first
        run with an empty kernel cache, below a second once its kernels are cached.
    warnings : list of str
        Where the run left the model's validity (:mod:`yarn_env.runtime.validity`); empty if nowhere.
    validity : dict
        ``max_strain`` [-] and ``max_step_turn`` [rad] over the run.
    energies : list of dict, one per report time
        ``{kinetic, strain, gravity, dissipated, work}`` [J]
        (:class:`~yarn_env.physics.budget.EnergyBudget`; ``dissipated`` and the gripper's
        ``work`` cumulative since ``t = 0``).
    momenta : list of dict, one per report time
        ``{linear (3,) [kg m/s], angular (3,) [kg m^2/s] about the origin}``.
    gripper_forces : list of (3,) lists [N], one per report time: the force the gripper
        exerts on the yarn (:func:`~yarn_env.physics.budget.gripper_force`).
    contacts : list of lists of dict, one per report time: the contact patches
        (:func:`~yarn_env.physics.terms.contact.patches`); empty without contact.
    contact : dict or None
        Over every accepted step: ``max_penetration`` [m] and ``bodies_touched`` (names);
        None for a scene without ``effects.contact``.
    partial : bool
        The run was interrupted (:class:`~yarn_env.interrupt.Interrupted`): every array and
        list ends at the last accepted step, ``t_stopped``, and holds only the report times
        reached by then.
    t_stopped : float [s]
        The time of the last accepted step (``t_end`` for a whole run).
    """

    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    report_times: np.ndarray
    snapshots: np.ndarray
    steps: int
    rejected: int
    wall_time_s: float
    stats: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    validity: dict = field(default_factory=dict)
    energies: list = field(default_factory=list)
    momenta: list = field(default_factory=list)
    gripper_forces: list = field(default_factory=list)
    contacts: list = field(default_factory=list)
    contact: dict | None = None
    compile_time_s: float = 0.0
    partial: bool = False
    t_stopped: float = 0.0


def stop_times(commands, stops, t_end: float) -> list[float]:
    """Sorted times of the gripper ``commands`` (``(time, velocity, ramp)``) and of the
    other ``stops`` (times [s]) in ``(0, t_end)``, then ``t_end``."""
    ev = set(t for t, _, _ in commands if 0.0 < t < t_end)
    ev.update(t for t in stops if 0.0 < t < t_end)
    ev.add(t_end)
    return sorted(ev)


def event_times(scene: Scene, t_end: float) -> list[float]:
    """Sorted gripper command times and report times in ``(0, t_end]``."""
    return stop_times(scene.gripper.commands(), scene.run.report_times, t_end)


def _command_at(commands, t: float):
    for t_c, v, ramp in commands:
        if abs(t_c - t) <= 1e-12:
            return v, ramp
    return None


def run_commands(model: Model, integrator, state: State, commands, t_end: float, on_step=None,
                 on_event=None, stops=()) -> None:
    """Advance ``state`` to ``t_end`` [s], giving the gripper each of ``commands``
    (``(time [s], velocity (3,) [m/s], ramp [s])``, the arguments of
    :meth:`~yarn_env.physics.model.Model.set_drive_velocity`) at its time; a command at
    ``t_end`` or later is not given. ``on_event(state)`` after each command time, each
    of ``stops`` (times [s]) and ``t_end``; ``on_step(state)`` after every accepted step."""
    cmd = _command_at(commands, state.t)
    if cmd is not None:
        model.set_drive_velocity(state, *cmd)
    for t_ev in stop_times(commands, stops, t_end):
        if t_ev <= state.t:
            continue
        integrator.advance(model, state, t_ev, on_step)
        state.t = t_ev
        if on_event is not None:
            on_event(state)
        cmd = _command_at(commands, t_ev)
        if cmd is not None and t_ev < t_end:
            model.set_drive_velocity(state, *cmd)


def drive_to(model: Model, integrator, scene: Scene, state: State, t_end: float, on_step=None,
             on_event=None) -> None:
    """Advance ``state`` to ``t_end`` following the scene's gripper schedule
    (:meth:`~yarn_env.scene.GripperSpec.commands`), stopping at its report times."""
    run_commands(model, integrator, state, scene.gripper.commands(), t_end, on_step, on_event,
                 scene.run.report_times)


def simulate(scene: Scene, model: Model | None = None, integrator=None, t_end: float | None = None,
             record: bool = True, progress: bool = False) -> Trajectory:
    """Integrate ``scene`` from rest to ``t_end`` (default ``scene.run.t_end``).

    Parameters
    ----------
    record : bool
        Keep every accepted step (for ``--out``); report snapshots are always kept.

    Raises :class:`~yarn_env.errors.SimulationError` (also its
    :class:`~yarn_env.errors.ValidityError`: a strain beyond
    :data:`yarn_env.runtime.validity.STRAIN_LIMIT`); lesser departures from the model's
    validity are in ``Trajectory.warnings``. A ``KeyboardInterrupt`` during the time loop
    (Ctrl-C) becomes :class:`~yarn_env.interrupt.Interrupted` whose ``partial`` is the
    trajectory up to the last accepted step (``Trajectory.partial``).
    progress : bool
        Show a tqdm bar over simulated time (closed, whatever ends the run).
    """
    with CompileClock() as clock:
        return _simulate(scene, model, integrator, t_end, record, progress, clock)


def _simulate(scene, model, integrator, t_end, record, progress, clock) -> Trajectory:
    """:func:`simulate` with the compile ``clock`` open."""
    warmup.start()   # a cold numba cache: the scene-independent kernels in a second process
    model = build_model(scene) if model is None else model
    integrator = make_integrator(scene.solver) if integrator is None else integrator
    integrator.reset()
    t_end = scene.run.t_end if t_end is None else float(t_end)
    state = model.initial_state()
    integrator.check_horizon(model, state, t_end)
    times, qs, vs = [0.0], [state.q.copy()], [state.v.copy()]
    reached = [0.0]   # the time of the last accepted step [s]
    report = [t for t in scene.run.report_times if t <= t_end]
    snaps = {}
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=t_end, unit="s sim", leave=False, disable=None, bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s")

    monitor = ValidityMonitor(model.n_nodes, model.l, getattr(integrator, "reports_every_step", True),
                               model.node_dof)
    monitor.reset(state.q)
    budget = EnergyBudget(model)
    commands = scene.gripper.commands()
    energies, momenta, grips, touches = {}, {}, {}, {}
    touch = ContactLog(model)

    def jump_at(s: State):
        cmd = _command_at(commands, s.t)
        if cmd is not None and cmd[1] == 0.0 and model.drive.size:
            budget.jump(s, cmd[0])

    def on_step(s: State):
        reached[0] = s.t
        monitor.observe(s, integrator.steps)
        budget.step(s)
        touch.observe(s)
        if record:
            times.append(s.t)
            qs.append(s.q.copy())
            vs.append(s.v.copy())
        if bar is not None:
            bar.update(s.t - bar.n)

    start = time.perf_counter()
    compiled_before = clock.seconds
    integrator.prepare(model, state)
    budget.start(state)

    def keep(s: State):
        snaps[s.t] = model.positions(s.q)
        energies[s.t] = budget.snapshot(s)
        m = momentum(model, s.q, s.v)
        momenta[s.t] = {k: [float(x) for x in val] for k, val in m.items()}
        grips[s.t] = [float(x) for x in gripper_force(model, s)]
        touches[s.t] = touch.contacts(s)

    if 0.0 in report:
        keep(state)
    if state.t < t_end:
        jump_at(state)

    def on_event(s: State):
        if s.t in report:
            keep(s)
        if s.t < t_end:
            jump_at(s)

    def result(partial: bool) -> Trajectory:
        wall = time.perf_counter() - start - (clock.seconds - compiled_before)
        n = min(len(times), len(qs), len(vs))   # an interrupt may land between the appends
        kept = [t for t in report if t in touches] if partial else report
        stats = {k: getattr(integrator, k) for k in ("newton_iterations", "factorizations", "nfev")
                 if hasattr(integrator, k)}
        return Trajectory(
            times=np.array(times[:n]), q=np.array(qs[:n]), v=np.array(vs[:n]),
            report_times=np.array(kept), snapshots=np.array([snaps[t] for t in kept]),
            steps=integrator.steps, rejected=integrator.rejected, wall_time_s=wall, stats=stats,
            warnings=monitor.warnings(), validity=monitor.summary(),
            energies=[energies[t] for t in kept], momenta=[momenta[t] for t in kept],
            gripper_forces=[grips[t] for t in kept], contacts=[touches[t] for t in kept],
            contact=touch.summary(), partial=partial, compile_time_s=clock.seconds,
            t_stopped=float(times[n - 1] if record else reached[0]))

    try:
        drive_to(model, integrator, scene, state, t_end, on_step, on_event)
    except KeyboardInterrupt:
        traj = result(partial=True)
        raise Interrupted(f"interrupted at t = {traj.t_stopped:.6g} s", partial=traj) from None
    finally:
        if bar is not None:
            bar.close()
    return result(partial=False)


class ContactLog:
    """The deepest penetration and the bodies touched over a run's accepted steps (a model
    without contact logs nothing)."""

    def __init__(self, model):
        self.term = contact_term(model)
        self.max_penetration = 0.0
        self.touched: set[str] = set()

    def observe(self, state) -> None:
        self.observe_q(state.q, state.v)

    def observe_q(self, q, v) -> None:
        """Log the contacts at ``q, v (n_dof,)``."""
        if self.term is None:
            return
        rows = self.term.points(q, v)
        if len(rows):
            self.max_penetration = max(self.max_penetration, float(rows[:, 6].max()))
            self.touched.update(self.term.geometry.names[int(b)] for b in np.unique(rows[:, 0]))

    def contacts(self, state) -> list:
        return [] if self.term is None else self.term.contacts(state.q, state.v)

    def summary(self) -> dict | None:
        if self.term is None:
            return None
        names = self.term.geometry.names
        return {"max_penetration": self.max_penetration,
                "bodies_touched": [n for n in names if n in self.touched]}
