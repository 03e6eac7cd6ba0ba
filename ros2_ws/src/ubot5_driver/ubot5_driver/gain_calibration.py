"""Calibration of each joint's effective current-to-torque gain (thesis 2.4.1, Figure 2.1).

Figure 2.1 plots the torque computed by eq. 2.2 with nominal values against the known applied
torque; the slope of the best-fit line is the efficiency of the back-driven system. Here the
slope is fitted through the origin by robust least squares (Huber IRLS), and the gain
multiplier the motor model applies is its inverse (computed * gain = applied).

Beyond the thesis: samples at the two breakaway currents of the stiction routine (3.2) under
known loads identify the current-sense scale, the true efficiency and the static friction
separately (`fit_breakaway`), because driving and back-driven breakaways see eta and 1/eta.

`save_gains` writes the gains file (`config/joint_torque_gains.yaml`), whose format and
reader live in `ubot5_description.joint_torque_gains`.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml
from ubot5_description.joint_torque_gains import ROOT_KEY


class GainCalibrationError(ValueError):
    """Too few or invalid samples, or fits that cannot be written."""


@dataclass(frozen=True)
class GainFit:
    """Fit of computed = slope * applied through the origin; gain = 1 / slope."""

    gain: float
    slope: float
    r_squared: float  # of the inliers: 1 - SS_res / SS_tot (SS_tot about their mean)
    residual_rms_nm: float  # RMS residual of the inliers [N m]
    samples: int
    outliers: int  # samples with a final Huber weight below 0.5
    method: str = "figure_2_1_slope"

    def as_dict(self) -> dict:
        return {k: (float(v) if isinstance(v, float | np.floating) else v)
                for k, v in asdict(self).items()}


@dataclass(frozen=True)
class BreakawayFit:
    """Identification from breakaway currents under known loads (per joint)."""

    gain: float  # multiplier on eq. 2.2: current_scale * eta_nominal / efficiency
    driving_gain: float  # multiplier on eq. 2.1: current_scale * efficiency / eta_nominal
    current_scale: float  # true current / measured current [-]
    efficiency: float  # identified gearbox efficiency [-]
    stiction_nm: float  # static friction [N m]
    r_squared: float
    residual_rms_a: float  # RMS residual of the currents [A]
    samples: int  # number of breakaway currents used
    method: str = "breakaway"

    def as_dict(self) -> dict:
        return {k: (float(v) if isinstance(v, float | np.floating) else v)
                for k, v in asdict(self).items()}


def _finite_pairs(x, y, what: str) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        raise GainCalibrationError(f"{what}: {x.size} vs {y.size} values")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise GainCalibrationError(f"{what}: NaN/Inf rejected")
    return x, y


def _huber_weights(residuals: np.ndarray, k: float = 1.345) -> np.ndarray:
    mad = np.median(np.abs(residuals - np.median(residuals)))
    scale = max(1.4826 * mad, 1e-12)
    u = np.abs(residuals) / (k * scale)
    return np.where(u <= 1.0, 1.0, 1.0 / np.maximum(u, 1e-12))


def fit_gain(computed_nm, applied_nm, robust: bool = True, iterations: int = 30) -> GainFit:
    """Slope of computed (eq. 2.2, nominal values) vs applied torque [N m], through the origin.

    Needs at least 2 samples with non-zero applied torque. Robust: Huber-weighted iteratively
    reweighted least squares, so a few bad samples (e.g. a stiction-held reading) barely move
    the slope.
    """
    y, x = _finite_pairs(computed_nm, applied_nm, "computed vs applied torques")
    if x.size < 2 or np.count_nonzero(x) < 2:
        raise GainCalibrationError("need at least 2 samples with a non-zero applied torque")
    w = np.ones_like(x)
    slope = float(x @ y / (x @ x))
    for _ in range(iterations if robust else 0):
        w = _huber_weights(y - slope * x)
        new = float((w * x) @ y / ((w * x) @ x))
        if abs(new - slope) <= 1e-12 * max(1.0, abs(slope)):
            slope = new
            break
        slope = new
    if not slope > 0:
        raise GainCalibrationError(f"fitted slope {slope:.4g} is not positive: the computed "
                                   "torques do not follow the applied ones")
    residuals = y - slope * x
    inliers = w >= 0.5
    res_in, y_in = residuals[inliers], y[inliers]
    ss_res = float(res_in @ res_in)
    ss_tot = float(((y_in - y_in.mean()) ** 2).sum()) if y_in.size else 0.0
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")
    rms = float(np.sqrt(np.mean(res_in ** 2))) if inliers.any() else float("nan")
    return GainFit(gain=1.0 / slope, slope=slope, r_squared=r2, residual_rms_nm=rms,
                   samples=int(x.size), outliers=int(np.count_nonzero(~inliers)))


def fit_breakaway(applied_load_nm, i_plus_a, i_minus_a, torque_per_amp_nm: float,
                  nominal_efficiency: float = 0.7, robust: bool = True) -> BreakawayFit:
    """Current scale, efficiency and stiction of one joint from breakaway currents [A] at known
    load torques [N m] (the torque the motor must supply to hold the load).

    Model (the simulator's and a real gearbox's efficiency band): a breakaway current whose
    sign agrees with its direction d is a driving one, i = (tau_L + d F) / (eta k c), else a
    back-driven one, i = eta (tau_L + d F) / (k c), with k = Kt Rg Rp and c = true/measured
    current. Needs loads on at least one side beyond the friction (back-driven breakaways)
    and at two distinct load values.
    """
    load, i_plus = _finite_pairs(applied_load_nm, i_plus_a, "loads vs i_plus")
    _, i_minus = _finite_pairs(applied_load_nm, i_minus_a, "loads vs i_minus")
    k = float(torque_per_amp_nm)
    loads = np.concatenate([load, load])
    currents = np.concatenate([i_plus, i_minus])
    direction = np.concatenate([np.ones(load.size), -np.ones(load.size)])
    driving = np.sign(currents) == direction
    if np.count_nonzero(~driving) < 2 or np.count_nonzero(driving) < 2:
        raise GainCalibrationError("need >= 2 driving and >= 2 back-driven breakaways (loads "
                                   "beyond the static friction)")
    if np.unique(np.round(load, 9)).size < 2:
        raise GainCalibrationError("need at least two distinct loads")
    # Linear in (a = 1/(eta k c), b = eta/(k c), aF, bF): solve, then refine F jointly.
    rows = np.zeros((currents.size, 4))
    rows[driving, 0] = loads[driving]
    rows[driving, 1] = direction[driving]
    rows[~driving, 2] = loads[~driving]
    rows[~driving, 3] = direction[~driving]
    w = np.ones(currents.size)
    for _ in range(30 if robust else 1):
        sw = np.sqrt(w)
        coef, *_ = np.linalg.lstsq(rows * sw[:, None], currents * sw, rcond=None)
        a, af, b, bf = coef
        if not (a > 0 and b > 0):
            raise GainCalibrationError(f"breakaway slopes not positive (a={a:.3g}, b={b:.3g})")
        friction = 0.5 * (af / a + bf / b)
        pred = np.where(driving, a, b) * (loads + direction * friction)
        if not robust:
            break
        w = _huber_weights(currents - pred)
    eta = float(np.sqrt(b / a))
    scale = float(1.0 / (k * np.sqrt(a * b)))
    if not 0.0 < eta <= 1.0:
        raise GainCalibrationError(f"identified efficiency {eta:.3f} outside (0, 1]")
    residuals = currents - pred
    ss_tot = float(((currents - currents.mean()) ** 2).sum())
    r2 = 1.0 - float(residuals @ residuals) / ss_tot if ss_tot > 0 else float("nan")
    return BreakawayFit(
        gain=scale * nominal_efficiency / eta, driving_gain=scale * eta / nominal_efficiency,
        current_scale=scale, efficiency=eta, stiction_nm=float(friction), r_squared=r2,
        residual_rms_a=float(np.sqrt(np.mean(residuals ** 2))), samples=int(currents.size))


# The gains file ------------------------------------------------------------------------------
def save_gains(path: Path | str, fits: dict, produced_by: str,
               nominal_efficiency: float | None = 0.7) -> Path:
    """Write per-joint fits (GainFit, BreakawayFit or plain dicts with at least `gain`)."""
    joints = {}
    for name, fit in fits.items():
        entry = fit.as_dict() if hasattr(fit, "as_dict") else dict(fit)
        if "gain" not in entry:
            raise GainCalibrationError(f"{name}: no gain")
        joints[str(name)] = entry
    doc = {ROOT_KEY: {
        "produced_by": str(produced_by),
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "nominal_efficiency": nominal_efficiency,
        "joints": joints}}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path
