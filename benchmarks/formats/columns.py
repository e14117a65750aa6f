"""The columns of a run's row in ``runs.csv`` / ``runs.parquet``.

The results store (:mod:`benchmarks.formats.storage`) checks rows against them and the harness
(:mod:`benchmarks.harness.records`) fills them, the statuses a row may hold being
:data:`methods.core.status.RUN_STATUSES`; ``RECORD_COLUMNS`` is the public column order,
columns added later come at its end (a folder written before them reads back with them empty).
"""

#: columns filled only in the rows of noisy cases, and only in those of tracking runs; ``sensors`` is
#: every row's sensor set (``lengths`` for a case without other sensors), the others are filled only
#: in the rows of cases with sensors (chi-square and its dof, predicted standard deviations)
NOISY_COLUMNS = ("noise_sigma", "nominal_position_error", "nominal_orientation_error")
SENSOR_COLUMNS = ("sensors", "chi_square", "chi_square_dof", "predicted_position_sd", "predicted_orientation_sd")
TRACKING_COLUMNS = ("steps", "median_step_s", "p99_step_s", "within_budget", "jumps", "step_budget_s")
#: filled only in the rows of tracking runs with sensors: the RMS over the steps of the position (m)
#: and orientation (rad) errors against the true path
TRACKING_SENSOR_COLUMNS = ("rms_position_error", "rms_orientation_error")
RECORD_COLUMNS = (
    "case_id", "method", "params", "repeat", "seed", "max_iterations", "time_limit",
    "status", "message", "converged", "success",
    "delta", "length_residual", "wrench_residual",
    "position_error", "orientation_error", "tension_error", "feasible", "stable", "stability", "equilibrium",
    "iterations", "nfev", "njev", "wall_time", "setup_time",
    "z", "history", "host", "solve_time", "robot", "scenario",
    *NOISY_COLUMNS, *TRACKING_COLUMNS, *SENSOR_COLUMNS, *TRACKING_SENSOR_COLUMNS,
)
KEY_COLUMNS = ("case_id", "method", "repeat")
