"""Sensitivity maps of one arm (thesis Figure 4.4).

With pan and twist fixed, each pixel of a square grid of end-effector positions around the
shoulder is mapped by the unique planar inverse kinematics (section 4.3,
`arm_kinematics.planar_ik`) to (tilt, elbow), and gets the major semi-axis of the horizontal
(or any other plane's) force and velocity ellipse at that configuration. The thesis's "(Y, Z)"
plane is the arm's sagittal plane: here base-frame x (forward, image right) and z (up, image
up) offsets from the shoulder. Small major axis = good sensing (dark); unreachable pixels are
NaN in the arrays and black in the images.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ubot5_force.arm_kinematics import ArmGeometry, fk_and_jacobian, planar_ik
from ubot5_force.ellipsoids import FORCE, VELOCITY, plane_cut


@dataclass(frozen=True)
class SensitivityMap:
    """Per-pixel IK solution and ellipse major axes; rows go up in z (row 0 = lowest z)."""

    x: np.ndarray  # (nx,) forward offsets of the pixel centres from the shoulder [m]
    z: np.ndarray  # (nz,) upward offsets [m]
    tilt: np.ndarray  # (nz, nx) [rad], NaN where unreachable
    elbow: np.ndarray  # (nz, nx) [rad], NaN where unreachable
    reachable: np.ndarray  # (nz, nx) bool
    force_major: np.ndarray  # (nz, nx) [N/(N m)], NaN where unreachable, may be +inf
    velocity_major: np.ndarray  # (nz, nx) [(m/s)/(rad/s)], NaN where unreachable
    end_effector: np.ndarray  # (nz, nx, 3) base-frame end-effector (FK of the IK), NaN if not
    pan: float
    twist: float
    side: str

    def configurations(self) -> np.ndarray:
        """(nz, nx, 4) joint configurations (tilt, pan, twist, elbow), NaN where unreachable."""
        pan = np.where(self.reachable, self.pan, np.nan)
        twist = np.where(self.reachable, self.twist, np.nan)
        return np.stack((self.tilt, pan, twist, self.elbow), axis=-1)


def compute_map(geom: ArmGeometry, size: int = 200, half_width: float | None = None,
                pan: float = 0.0, twist: float = 0.0, normal=None) -> SensitivityMap:
    """A size x size sensitivity map over [-half_width, half_width]^2 around the shoulder.

    `half_width` defaults to 1.05 times the arm's reach; `normal` is the cutting plane's
    normal (default horizontal). Vectorised over all pixels.
    """
    if size < 2:
        raise ValueError("a sensitivity map needs at least 2 x 2 pixels")
    half = 1.05 * geom.reach if half_width is None else float(half_width)
    step = 2 * half / size
    centres = -half + step * (np.arange(size) + 0.5)
    dx, dz = np.meshgrid(centres, centres)  # (z row, x column)
    tilt, elbow, reachable = planar_ik(geom, dx, dz, pan, twist)
    q = np.stack((tilt[reachable], np.full(reachable.sum(), pan),
                  np.full(reachable.sum(), twist), elbow[reachable]), axis=-1)
    position, jac = fk_and_jacobian(geom, q)
    force = np.full(dx.shape, np.nan)
    velocity = np.full(dx.shape, np.nan)
    ee = np.full(dx.shape + (3,), np.nan)
    force[reachable] = plane_cut(FORCE, jac, normal).major
    velocity[reachable] = plane_cut(VELOCITY, jac, normal).major
    ee[reachable] = position
    return SensitivityMap(x=centres, z=centres.copy(), tilt=tilt, elbow=elbow,
                          reachable=reachable, force_major=force, velocity_major=velocity,
                          end_effector=ee, pan=float(pan), twist=float(twist), side=geom.side)


def to_image(values: np.ndarray, reachable: np.ndarray, saturation_percentile: float = 95.0,
             scale_max: float | None = None) -> np.ndarray:
    """Grayscale uint8 image, top row = highest z: intensity proportional to `values`.

    Intensity = 255 * value / scale_max, saturated white above `scale_max` (default: the
    `saturation_percentile` of the finite reachable values, which "best represents the range"
    as the thesis puts it when some values are unbounded); unreachable pixels are 0 (black).
    """
    finite = reachable & np.isfinite(values)
    if scale_max is None:
        scale_max = float(np.percentile(values[finite], saturation_percentile)) \
            if finite.any() else 1.0
    with np.errstate(invalid="ignore"):
        level = np.clip(np.nan_to_num(values, nan=0.0, posinf=np.inf) / scale_max, 0.0, 1.0)
    image = np.where(reachable, np.round(255 * level), 0).astype(np.uint8)
    return image[::-1]


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write a grayscale uint8 image as a PNG (matplotlib, Agg; no figure)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import image as mpimg

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mpimg.imsave(path, image, cmap="gray", vmin=0, vmax=255)
    return path


def write_map_pngs(sensitivity: SensitivityMap, directory: str | Path,
                   saturation_percentile: float = 95.0) -> tuple[Path, Path]:
    """Raw pixel PNGs of the force (left panel of Figure 4.4) and velocity (right) maps."""
    directory = Path(directory)
    force = write_png(directory / "force_sensitivity_map.png",
                      to_image(sensitivity.force_major, sensitivity.reachable,
                               saturation_percentile))
    velocity = write_png(directory / "velocity_sensitivity_map.png",
                         to_image(sensitivity.velocity_major, sensitivity.reachable,
                                  saturation_percentile))
    return force, velocity
