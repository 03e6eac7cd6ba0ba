"""Motor-current readings as the LMD18200 current sense and the 12-bit ADC report them.

Per channel: a gain error and zero offset (from the robot's `HardwareTruth`), a thermal drift
that raises the gain while the H-bridge and motor heat up, Gaussian noise, quantisation to
the ADC's 1.6 mA steps and clipping to its range (thesis 2.4.1).
"""

from __future__ import annotations

import numpy as np
from ubot5_description.actuators import ActuatorTable

from ubot5_sim.hardware_truth import HardwareTruth

ADC_MIN_CODE = -2048  # 12-bit signed ADC codes
ADC_MAX_CODE = 2047


class CurrentSenseBank:
    """All joints' current-sense channels (arrays in the actuator table's joint order).

    Call `update_thermal` once per physics step with the true motor currents, and `read`
    whenever the robot's software samples the currents.
    """

    def __init__(self, truth: HardwareTruth, table: ActuatorTable, rng: np.random.Generator):
        if tuple(truth.joint_names) != tuple(table.joint_names):
            raise ValueError("hardware truth and actuator table list different joints: "
                             f"{truth.joint_names} vs {table.joint_names}")
        n = len(table.joint_names)
        self._truth = truth
        self._rng = rng
        self.adc_lsb_a = float(table.adc_lsb_a)
        self._gain_codes_per_a = truth.sense_gain_factor / self.adc_lsb_a
        self._offset_codes = truth.sense_offset_a / self.adc_lsb_a
        self._noise_std_codes = truth.sense_noise_std_a / self.adc_lsb_a
        # Heating state, already scaled to the gain increase it would settle at [-].
        self._heating = np.zeros(n)
        self._drift_fraction = np.zeros(n)
        self._effective_codes_per_a = self._gain_codes_per_a.copy()
        self._last_current_a = np.zeros(n)
        self._decay = np.ones(n)
        self._heating_per_a2_step = np.zeros(n)
        self._cached_dt_s = None
        self._scratch = np.empty(n)
        self._noise = np.empty(n)

    def reset(self) -> None:
        """Back to a cold robot (no drift)."""
        self._heating.fill(0.0)
        self._drift_fraction.fill(0.0)
        self._last_current_a.fill(0.0)
        np.copyto(self._effective_codes_per_a, self._gain_codes_per_a)

    def update_thermal(self, true_current_a: np.ndarray, dt_s: float) -> None:
        """Advance the heating of each channel by `dt_s` [s] at the true currents [A].

        Exact for currents held constant over the step: h <- a h + (1 - a) k I^2 with
        a = exp(-dt / tau).
        """
        if dt_s != self._cached_dt_s:
            if not dt_s > 0:
                raise ValueError(f"dt_s must be > 0, got {dt_s}")
            np.exp(-dt_s / self._truth.sense_drift_time_constant_s, out=self._decay)
            np.multiply(1.0 - self._decay, self._truth.sense_drift_fraction_per_a2,
                        out=self._heating_per_a2_step)
            self._cached_dt_s = dt_s
        np.copyto(self._last_current_a, true_current_a)
        scratch = self._scratch
        np.multiply(self._last_current_a, self._last_current_a, out=scratch)
        scratch *= self._heating_per_a2_step
        self._heating *= self._decay
        self._heating += scratch
        np.minimum(self._heating, self._truth.sense_drift_max_fraction, out=self._drift_fraction)
        np.multiply(self._gain_codes_per_a, self._drift_fraction, out=self._effective_codes_per_a)
        self._effective_codes_per_a += self._gain_codes_per_a

    def read(self, true_current_a: np.ndarray) -> np.ndarray:
        """Measured motor currents [A] for the true currents [A]: a new array.

        gain * (1 + drift) * I + offset + noise, quantised to the ADC's LSB and clipped to
        its range.
        """
        codes = np.multiply(true_current_a, self._effective_codes_per_a)
        noise = self._rng.standard_normal(out=self._noise)
        noise *= self._noise_std_codes
        codes += noise
        codes += self._offset_codes
        np.rint(codes, out=codes)
        np.maximum(codes, ADC_MIN_CODE, out=codes)
        np.minimum(codes, ADC_MAX_CODE, out=codes)
        codes *= self.adc_lsb_a
        return codes

    @property
    def drift_fraction(self) -> np.ndarray:
        """Truth: current gain increase of each channel due to heating [-] (a copy)."""
        return self._drift_fraction.copy()

    @property
    def drift_a(self) -> np.ndarray:
        """Truth: the heating part of the reading at the last `update_thermal` current [A].

        A new array; the part of `read()` that a cold channel would not show.
        """
        return self._truth.sense_gain_factor * self._drift_fraction * self._last_current_a
