"""Everything with ``predict()``: the scripted schedules and their actions, the residual base
and the abort gate, the NumPy policy of a trained agent (its weights: ``yarn_env/policies/trained/``),
episodes, rollouts and the schedule planner. Above the task (:mod:`yarn_env.piecing`), below the
tools."""
