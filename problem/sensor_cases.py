"""Cases with sensors beyond the lengths: the readings of a sensor set at a case's true
equilibrium, with seeded noise, and the noise-free readings beside them (docs/sensors.md).

A :class:`SensorCase` keeps the generating equilibrium as its truth; its ``lengths`` are the
*measured* (noisy) lengths, so its truth solves the noise-free lengths ``nominal_lengths``, not
its own (a case file checks it against those). Its case-file columns (:meth:`SensorCase.extra_columns`):
``sensors`` (the set's label), the readings ``swivel1..n, wrap1..n, roll, pitch, yaw, load1..n``
(SI units, radians), the noise-free values ``nominal_l1..n, nominal_swivel1..n, ...`` and each
quantity's standard deviation ``sigma_lengths, sigma_swivel, ...`` (the one the estimator weighs
by: :attr:`problem.sensors.Noise.effective_sigma`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from . import sensors
from .poses import Case
from .robot import Robot

#: the case-file column of a sensor set's label
SENSORS_COLUMN = "sensors"
#: the prefix of a noise-free value's column and that of a quantity's sigma
NOMINAL_PREFIX, SIGMA_PREFIX = "nominal_", "sigma_"
#: a per-cable quantity's column stem (``l1``, ``swivel1``, ``load1``)
CABLE_STEMS = {"lengths": "l", "swivel": "swivel", "wrap": "wrap", "loads": "load"}
#: a subseed key: the noise of case k is drawn from SeedSequence([seed, NOISE_KEY, k])
NOISE_KEY = 24


def quantity_columns(quantity: str, n_cables: int) -> list[str]:
    """The case-file columns of a quantity's readings: ``swivel1..n`` per cable, ``roll`` per pose."""
    if quantity in sensors.PER_CABLE:
        return [f"{CABLE_STEMS[quantity]}{i}" for i in range(1, n_cables + 1)]
    return [quantity]


@dataclass(frozen=True)
class SensorCase(Case):
    """A case read by a sensor set: ``lengths`` measured, ``truth`` the generating equilibrium.

    Parameters
    ----------
    measurements
        The other sensors' readings and every quantity's sigma.
    noise_free
        Quantity -> its noise-free values at the truth, ``lengths`` included (SI units).
    """

    measurements: sensors.Measurements | None = None
    noise_free: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def nominal_lengths(self) -> np.ndarray:
        """The noise-free lengths, which the truth solves."""
        return self.noise_free["lengths"]

    @property
    def extra_columns(self) -> dict[str, float | str]:
        """The columns a case file writes for it (module docstring)."""
        assert self.measurements is not None, "a sensor case has its readings"
        m, n = self.measurements, len(self.lengths)
        out: dict[str, float | str] = {SENSORS_COLUMN: m.label}
        for q in m.quantities[1:]:
            out.update(zip(quantity_columns(q, n), np.reshape(m.values[q], -1), strict=True))
        for q in m.quantities:
            values = np.reshape(self.noise_free[q], -1)
            out.update({NOMINAL_PREFIX + c: v for c, v in zip(quantity_columns(q, n), values, strict=True)})
        out.update({SIGMA_PREFIX + q: m.sigmas[q] for q in m.quantities})
        return out


def read_case(robot: Robot, case: Case, sensor_set: Sequence[str], noise: Mapping[str, sensors.Noise],
              rng: np.random.Generator) -> SensorCase:
    """``case`` read by ``sensor_set`` at its truth with ``noise`` drawn from ``rng``.

    Raises
    ------
    SensorError
        The robot cannot carry the set, or the truth has a slack cable (the models assume taut cables).
    """
    if np.any(case.truth[6:] <= 0):
        raise sensors.SensorError(f"case {case.case_id!r} has a slack cable; the sensor models assume taut cables")
    nominal = sensors.measure(robot, case.truth, sensor_set)
    readings = sensors.noisy_readings(nominal, noise, rng)
    sigmas = {q: noise[sensors.sensor_of(q)].effective_sigma for q in nominal}
    measurements = sensors.make_measurements(robot, sensor_set, readings, sigmas)
    return SensorCase(case.case_id, readings["lengths"], case.truth, case.ambiguous, measurements=measurements,
                      noise_free=nominal)


def sensor_cases(robot: Robot, cases: Sequence[Case], sensor_set: Sequence[str],
                 noise: Mapping[str, sensors.Noise], seed: int) -> list[SensorCase]:
    """Every case read by ``sensor_set``, case k's noise from SeedSequence([seed, NOISE_KEY, k])."""
    sensors.check_robot(robot, sensor_set)
    return [
        read_case(robot, case, sensor_set, noise, np.random.default_rng(np.random.SeedSequence([seed, NOISE_KEY, k])))
        for k, case in enumerate(cases)
    ]
