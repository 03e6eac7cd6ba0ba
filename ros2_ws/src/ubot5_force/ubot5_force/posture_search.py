"""Best sensing postures of an arm (thesis Figures 4.5, 4.6 and section 5.2.1).

* Best force posture: the configuration, over a grid of all four arm joints, whose plane
  (default horizontal) force ellipse has the smallest major semi-axis: the least maximum
  in-plane force a unit joint-torque vector can produce, i.e. the most torque per unit force.
* Best velocity posture: likewise for the velocity ellipse (the most joint motion per unit
  in-plane end-effector displacement).
* Bumper posture (section 5.2.1): the same grid restricted to configurations whose
  end-effector centre is at least `min_height_above_ground_m` above the ground, no higher than
  `max_height_above_shoulder_m` above the shoulder (default 0: the thesis's hand-picked region
  is "near the bottom" of Figure 5.1; `None` lifts it, and the optimum then holds the arm up
  above the shoulder), at least `front_margin_m` and at most `max_ahead_m` ahead of the front
  of the body (the foremost point of the non-arm collision shapes, wheels included), with pan
  and twist fixed as in the thesis (pan 0, twist 0.1 rad outward; `None` searches the joint).
  The thesis picked a region by hand because force and velocity axes have different units;
  here the hybrid score is dimensionless, a weighted Chebyshev (minimax) compromise:

      score = max((F / F*)^(2 w), (V / V*)^(2 (1 - w)))

  with F, V the force and velocity major semi-axes and F*, V* their smallest values over the
  feasible set: each sensitivity relative to the best the restrictions allow, and the score is
  the worse of the two (>= 1; 1 would be a configuration best at both). w = `force_weight`;
  0.5 (default) gives max(F/F*, V/V*), the most balanced posture. A weighted geometric mean
  (F/F*)^w (V/V*)^(1-w) was rejected: at w = 0.5 it ranks by F V alone, which for a
  decoupled horizontal cut is sqrt(cond) of the horizontal block of J J^T, so it measures
  isotropy and is nearly flat along the force-versus-displacement trade-off (without the
  height cap its 5- and 1-degree optima were a raised straight arm and a low folded one,
  with scores within 1 %).

Singularities: at a kinematic singularity the in-plane velocity ellipse can collapse (e.g. the
straight arm held out sideways moves its end-effector only vertically), so "smallest velocity
major axis" is won by configurations that cannot be displaced horizontally at all, and whose
horizontal contact forces reach no joint torque either. The velocity and bumper searches
therefore skip configurations whose Jacobian's smallest singular value (the shortest
velocity-ellipsoid semi-axis) is below a guard (default 0.01 m/rad, 2.5 % of the reach;
0 disables). The criterion's infimum is 0, so the best velocity posture is the best one at
least that far from singular (a nearly folded arm; on the 5-degree grid the same for guards
from 1e-4 to 1e-2 m/rad). The force search needs no guard (an in-plane singularity makes the
force axis infinite, so it loses anyway; an out-of-plane one, like the straight hanging arm
that cannot move along itself, does not hurt horizontal force sensing) and has none by
default.

Grids: each joint takes the multiples of the resolution inside its limits plus both limits
(so 0, straight and fully folded are always on the grid). All work is vectorised in chunks
(no per-configuration Python loop). Ties (equal scores to a relative 1e-9, e.g. twist is
irrelevant with a straight elbow) are broken by the smallest |q|. The two arms are mirror
images with mirrored joint conventions, so one arm's result applies to the other unchanged.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ubot5_force.arm_kinematics import JOINTS, ArmGeometry, fk_and_jacobian, load_arm
from ubot5_force.ellipsoids import (
    FORCE,
    VELOCITY,
    gram,
    plane_basis,
    plane_cut,
    smallest_singular_value,
)

BUMPER = "bumper"
MODES = (FORCE, VELOCITY, BUMPER)
DEFAULT_RESOLUTION_RAD = math.radians(5.0)
DEFAULT_MAX_CONFIGURATIONS = 30_000_000
DEFAULT_MIN_SINGULAR_VALUE = 0.01  # [m/rad]
_CHUNK = 200_000
_TIE_RTOL = 1e-9
DEFAULT_BUMPER_CONFIG = Path(__file__).resolve().parents[1] / "config" / "bumper_posture.yaml"


def joint_values(lower: float, upper: float, resolution: float) -> np.ndarray:
    """Multiples of `resolution` inside (lower, upper), plus both limits.

    Multiples within 1e-6 rad of a limit are dropped (the URDF rounds pi/2 to 1.57079633).
    """
    if not resolution > 0:
        raise ValueError(f"resolution must be > 0 rad, not {resolution}")
    k = np.arange(math.floor(lower / resolution), math.ceil(upper / resolution) + 1)
    inside = k * resolution
    inside = inside[(inside > lower + 1e-6) & (inside < upper - 1e-6)]
    return np.concatenate(([lower], inside, [upper]))


def joint_grid(geom: ArmGeometry, resolution: float, fixed: dict | None = None) -> list:
    """Per-joint value arrays (tilt, pan, twist, elbow); `fixed` maps joint name -> value."""
    fixed = fixed or {}
    axes = []
    for i, name in enumerate(JOINTS):
        if fixed.get(name) is not None:
            value = float(fixed[name])
            if not geom.lower[i] - 1e-12 <= value <= geom.upper[i] + 1e-12:
                raise ValueError(f"{name} = {value} rad is outside its limits "
                                 f"[{geom.lower[i]:.4f}, {geom.upper[i]:.4f}]")
            axes.append(np.array([value]))
        else:
            axes.append(joint_values(geom.lower[i], geom.upper[i], resolution))
    return axes


def grid_size(axes) -> int:
    return int(np.prod([len(a) for a in axes], dtype=np.int64))


def _chunks(axes, chunk: int = _CHUNK):
    """Configurations of the Cartesian product of `axes`, (m, 4) arrays in C order."""
    shape = tuple(len(a) for a in axes)
    total = grid_size(axes)
    for start in range(0, total, chunk):
        idx = np.unravel_index(np.arange(start, min(total, start + chunk)), shape)
        yield np.stack([a[i] for a, i in zip(axes, idx)], axis=-1)


def evaluate(geom: ArmGeometry, q, normal=None) -> dict:
    """End-effector positions, force/velocity ellipse axes and sigma_min for q (..., 4)."""
    position, jac = fk_and_jacobian(geom, q)
    g = gram(jac)
    force = plane_cut(FORCE, normal=normal, gram_matrix=g)
    velocity = plane_cut(VELOCITY, normal=normal, gram_matrix=g)
    return {"position": position, "force_major": force.major, "force_minor": force.minor,
            "velocity_major": velocity.major, "velocity_minor": velocity.minor,
            "sigma_min": smallest_singular_value(gram_matrix=g)}


@dataclass
class Posture:
    """A searched posture with its ellipse axes (semi-axis lengths) and score."""

    mode: str
    side: str
    joint_names: tuple
    positions_rad: np.ndarray  # (tilt, pan, twist, elbow)
    score: float  # what the search minimised
    force_major: float  # [N/(N m)]
    force_minor: float
    velocity_major: float  # [(m/s)/(rad/s)]
    velocity_minor: float
    end_effector: np.ndarray  # base frame [m]
    sigma_min: float  # smallest singular value of the Jacobian [m/rad]
    resolution_rad: float
    evaluated: int  # configurations evaluated
    seconds: float
    extra: dict = field(default_factory=dict)

    @property
    def major_axis(self) -> float:
        """The major semi-axis of the mode's ellipse (force ellipse for the bumper)."""
        return self.velocity_major if self.mode == VELOCITY else self.force_major

    @property
    def minor_axis(self) -> float:
        return self.velocity_minor if self.mode == VELOCITY else self.force_minor

    def as_dict(self) -> dict:
        """JSON-ready summary (angles in rad)."""
        out = {
            "side": self.side,
            "joints_rad": {n: float(v) for n, v in zip(self.joint_names, self.positions_rad)},
            "positions_rad": [float(v) for v in self.positions_rad],
            "positions_deg": [round(math.degrees(v), 3) for v in self.positions_rad],
            "score": float(self.score),
            "force_major_axis": float(self.force_major),
            "force_minor_axis": float(self.force_minor),
            "velocity_major_axis": float(self.velocity_major),
            "velocity_minor_axis": float(self.velocity_minor),
            "end_effector_xyz_m": [float(v) for v in self.end_effector],
            "sigma_min_m_per_rad": float(self.sigma_min),
            "resolution_rad": float(self.resolution_rad),
            "configurations_evaluated": int(self.evaluated),
        }
        out.update(self.extra)
        return out


class _RunningBest:
    """Smallest score over chunks, with every configuration tied with it (relative 1e-9)."""

    def __init__(self):
        self.best = math.inf
        self.q = np.empty((0, 4))
        self.score = np.empty(0)

    def update(self, q, score):
        finite = np.isfinite(score)
        if not finite.any():
            return
        self.best = min(self.best, float(score[finite].min()))
        limit = self.best * (1 + _TIE_RTOL) + 1e-300
        keep_old = self.score <= limit
        keep_new = finite & (score <= limit)
        self.q = np.concatenate((self.q[keep_old], q[keep_new]))
        self.score = np.concatenate((self.score[keep_old], score[keep_new]))

    def pick(self) -> np.ndarray | None:
        if not len(self.q):
            return None
        return self.q[int(np.argmin(np.einsum("ij,ij->i", self.q, self.q)))]


def _posture(geom, mode, q, score, resolution, evaluated, seconds, normal, extra=None):
    values = evaluate(geom, q, normal)
    return Posture(mode=mode, side=geom.side, joint_names=geom.joint_names,
                   positions_rad=np.asarray(q, float), score=float(score),
                   force_major=float(values["force_major"]),
                   force_minor=float(values["force_minor"]),
                   velocity_major=float(values["velocity_major"]),
                   velocity_minor=float(values["velocity_minor"]),
                   end_effector=values["position"],
                   sigma_min=float(values["sigma_min"]), resolution_rad=float(resolution),
                   evaluated=evaluated, seconds=seconds, extra=extra or {})


def _check_size(axes, max_configurations):
    n = grid_size(axes)
    if n > max_configurations:
        raise ValueError(f"the grid has {n} configurations, more than the limit "
                         f"{max_configurations}: use a coarser resolution")
    return n


def search_best(geom: ArmGeometry, resolution: float = DEFAULT_RESOLUTION_RAD, normal=None,
                fixed: dict | None = None, max_configurations: int = DEFAULT_MAX_CONFIGURATIONS,
                velocity_min_singular_value: float = DEFAULT_MIN_SINGULAR_VALUE,
                force_min_singular_value: float = 0.0, progress=None) -> dict[str, Posture]:
    """Best force and best velocity postures over the joint grid, in one vectorised pass.

    Returns {"force": Posture, "velocity": Posture}. Configurations with sigma_min(J) below
    the mode's guard are skipped. `progress(done, total)` is called after each chunk.
    """
    guards = {FORCE: force_min_singular_value, VELOCITY: velocity_min_singular_value}
    plane_basis(normal)  # validates the normal
    axes = joint_grid(geom, resolution, fixed)
    total = _check_size(axes, max_configurations)
    start = time.perf_counter()
    best = {FORCE: _RunningBest(), VELOCITY: _RunningBest()}
    done = 0
    for q in _chunks(axes):
        _, jac = fk_and_jacobian(geom, q)
        g = gram(jac)
        sigma = smallest_singular_value(gram_matrix=g)
        for mode in (FORCE, VELOCITY):
            major = plane_cut(mode, normal=normal, gram_matrix=g).major
            best[mode].update(q, np.where(sigma >= guards[mode], major, np.inf))
        done += len(q)
        if progress is not None:
            progress(done, total)
    seconds = time.perf_counter() - start
    out = {}
    for mode, running in best.items():
        q = running.pick()
        if q is None:
            raise ValueError(f"no configuration has a finite {mode} major axis and "
                             f"sigma_min >= {guards[mode]}")
        out[mode] = _posture(geom, mode, q, running.best, resolution, total, seconds, normal,
                             {"ties": int(len(running.q)),
                              "min_singular_value_m_per_rad": float(guards[mode])})
    return out


@dataclass(frozen=True)
class BumperRestrictions:
    """Where the bumper end-effector may be (section 5.2.1); lengths in m, angles in rad."""

    min_height_above_ground_m: float = 0.30  # end-effector centre above the ground
    max_height_above_shoulder_m: float | None = 0.0  # ... and at most this above the shoulder
    front_margin_m: float = 0.05  # centre at least this far ahead of the body's front
    max_ahead_m: float = 0.25  # ... and at most this far ahead of it
    pan_rad: float | None = 0.0  # fixed pan (None: searched)
    twist_rad: float | None = 0.1  # fixed twist: thesis 5.3, 0.1 rad outward (None: searched)
    force_weight: float = 0.5  # w in score = max((F/F*)^(2w), (V/V*)^(2(1-w)))

    def validate(self) -> None:
        if self.max_ahead_m < self.front_margin_m:
            raise ValueError("max_ahead_m must be >= front_margin_m")
        if not 0.0 <= self.force_weight <= 1.0:
            raise ValueError("force_weight must be in [0, 1]")


def bumper_feasible(geom: ArmGeometry, position, restrictions: BumperRestrictions):
    """Whether end-effector centres (..., 3) satisfy the bumper restrictions."""
    position = np.asarray(position, dtype=float)
    ahead = position[..., 0] - geom.body_front_x
    height = position[..., 2] - geom.ground_z
    ok = ((height >= restrictions.min_height_above_ground_m)
          & (ahead >= restrictions.front_margin_m) & (ahead <= restrictions.max_ahead_m))
    if restrictions.max_height_above_shoulder_m is not None:
        ok &= position[..., 2] - geom.shoulder[2] <= restrictions.max_height_above_shoulder_m
    return ok


def hybrid_score(force_major, velocity_major, force_best, velocity_best,
                 force_weight: float = 0.5):
    """max((F/F*)^(2w), (V/V*)^(2(1-w))), elementwise; +inf where an axis is inf or NaN."""
    f = np.asarray(force_major, float) / force_best
    v = np.asarray(velocity_major, float) / velocity_best
    with np.errstate(invalid="ignore", over="ignore"):
        score = np.maximum(f ** (2 * force_weight), v ** (2 * (1 - force_weight)))
    return np.where(np.isfinite(score), score, np.inf)


def search_bumper(geom: ArmGeometry, restrictions: BumperRestrictions | None = None,
                  resolution: float = DEFAULT_RESOLUTION_RAD, normal=None,
                  max_configurations: int = DEFAULT_MAX_CONFIGURATIONS,
                  min_singular_value: float = DEFAULT_MIN_SINGULAR_VALUE) -> Posture:
    """Best hybrid force-and-displacement bumper posture within the restrictions."""
    restrictions = restrictions or BumperRestrictions()
    restrictions.validate()
    plane_basis(normal)
    axes = joint_grid(geom, resolution, {"pan": restrictions.pan_rad,
                                         "twist": restrictions.twist_rad})
    total = _check_size(axes, max_configurations)
    start = time.perf_counter()
    qs, forces, velocities = [], [], []
    for q in _chunks(axes):
        values = evaluate(geom, q, normal)
        keep = bumper_feasible(geom, values["position"], restrictions)
        keep &= np.isfinite(values["force_major"]) & (values["velocity_major"] > 0)
        keep &= values["sigma_min"] >= min_singular_value
        qs.append(q[keep])
        forces.append(values["force_major"][keep])
        velocities.append(values["velocity_major"][keep])
    q, force, velocity = np.concatenate(qs), np.concatenate(forces), np.concatenate(velocities)
    if not len(q):
        raise ValueError(f"no {geom.side} arm configuration satisfies the bumper restrictions "
                         f"{asdict(restrictions)}")
    f_best, v_best = float(force.min()), float(velocity.min())
    score = hybrid_score(force, velocity, f_best, v_best, restrictions.force_weight)
    running = _RunningBest()
    running.update(q, score)
    seconds = time.perf_counter() - start
    extra = {"feasible_configurations": int(len(q)), "force_major_best_feasible": f_best,
             "velocity_major_best_feasible": v_best, "ties": int(len(running.q)),
             "min_singular_value_m_per_rad": float(min_singular_value),
             "restrictions": asdict(restrictions)}
    return _posture(geom, BUMPER, running.pick(), running.best, resolution, total, seconds,
                    normal, extra)


def search(geom: ArmGeometry, mode: str, resolution: float = DEFAULT_RESOLUTION_RAD,
           normal=None, restrictions: BumperRestrictions | None = None,
           max_configurations: int = DEFAULT_MAX_CONFIGURATIONS,
           min_singular_value: float = DEFAULT_MIN_SINGULAR_VALUE) -> Posture:
    """The best posture for `mode` ("force", "velocity" or "bumper").

    `min_singular_value` guards the velocity and bumper searches; the force search has none.
    """
    if mode == BUMPER:
        return search_bumper(geom, restrictions, resolution, normal, max_configurations,
                             min_singular_value)
    if mode not in (FORCE, VELOCITY):
        raise ValueError(f"mode must be one of {MODES}, not {mode!r}")
    guard = {"velocity_min_singular_value": min_singular_value} if mode == VELOCITY else \
        {"force_min_singular_value": 0.0}
    return search_best(geom, resolution, normal, max_configurations=max_configurations,
                       **guard)[mode]


def bumper_config(posture: Posture, urdf=None, produced_by: str = "") -> dict:
    """The navigator's bumper-posture config: both arms (mirrored: same angles), scores, how."""
    if posture.mode != BUMPER:
        raise ValueError("bumper_config needs a bumper posture")
    angles = [float(v) for v in posture.positions_rad]
    arms = {}
    for side in ("left", "right"):
        names = load_arm(side, urdf).joint_names
        arms[side] = {"joint_names": list(names), "positions_rad": list(angles)}  # no aliases
    extra = posture.extra
    return {"bumper_posture": {
        "left": arms["left"],
        "right": arms["right"],
        "joint_names": arms["left"]["joint_names"] + arms["right"]["joint_names"],
        "positions_rad": angles + angles,
        "positions_deg": [round(math.degrees(v), 3) for v in angles],
        "scores": {
            "hybrid_score": float(posture.score),
            "force_weight": float(extra["restrictions"]["force_weight"]),
            "force_major_axis_n_per_nm": float(posture.force_major),
            "force_minor_axis_n_per_nm": float(posture.force_minor),
            "velocity_major_axis_m_per_rad": float(posture.velocity_major),
            "velocity_minor_axis_m_per_rad": float(posture.velocity_minor),
            "force_major_axis_best_feasible": float(extra["force_major_best_feasible"]),
            "velocity_major_axis_best_feasible": float(extra["velocity_major_best_feasible"]),
        },
        "end_effector_xyz_m": {side: [float(posture.end_effector[0]),
                                      float(posture.end_effector[1]) * (1 if side ==
                                                                        posture.side else -1),
                                      float(posture.end_effector[2])]
                               for side in ("left", "right")},
        "restrictions": {k: (None if v is None else float(v))
                         for k, v in extra["restrictions"].items()},
        "produced_by": {
            "function": "ubot5_force.posture_search.search_bumper",
            "command": produced_by,
            "searched_arm": posture.side,
            "resolution_rad": float(posture.resolution_rad),
            "plane": "horizontal",
            "configurations_evaluated": int(posture.evaluated),
            "feasible_configurations": int(extra["feasible_configurations"]),
            "min_singular_value_m_per_rad": float(extra["min_singular_value_m_per_rad"]),
            "score": "max((F/F*)^(2w), (V/V*)^(2(1-w))): F, V major semi-axes of the "
                     "horizontal force and velocity ellipses, F*, V* their minima over the "
                     "feasible set, w = force_weight",
        },
    }}


def write_bumper_config(path: str | Path, config: dict) -> Path:
    """Write `bumper_config(...)` as YAML with a header comment."""
    import yaml

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = ("# Bumper arm posture for the maze navigator (thesis section 5.2.1).\n"
              "# Generated by `scripts/experiment conditioning`: do not edit by hand.\n")
    path.write_text(header + yaml.safe_dump(config, sort_keys=False, default_flow_style=None))
    return path


def bumper_config_path() -> Path:
    """Where readers find the bumper config: ubot5_force's installed share directory when the
    ament index knows the package and it holds the file, else the source tree's
    (`DEFAULT_BUMPER_CONFIG`, which the experiment writes)."""
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )
    except ImportError:
        return DEFAULT_BUMPER_CONFIG
    try:
        share = Path(get_package_share_directory("ubot5_force"))
    except (PackageNotFoundError, OSError):  # OSError: no AMENT_PREFIX_PATH at all
        return DEFAULT_BUMPER_CONFIG
    installed = share / "config" / DEFAULT_BUMPER_CONFIG.name
    return installed if installed.exists() else DEFAULT_BUMPER_CONFIG


def load_bumper_config(path: str | Path | None = None) -> dict[str, float]:
    """Joint name -> angle [rad] for both arms, from a bumper-posture config file
    (default `bumper_config_path()`)."""
    import yaml

    data = yaml.safe_load(Path(path or bumper_config_path()).read_text())["bumper_posture"]
    return {n: float(v) for n, v in zip(data["joint_names"], data["positions_rad"])}
