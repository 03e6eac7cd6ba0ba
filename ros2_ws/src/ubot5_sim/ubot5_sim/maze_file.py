"""Maze files: walls as segments in YAML.

    walls:            # [m], world frame
      - [x0, y0, x1, y1]
    thickness_m: 0.05 # optional
"""

from __future__ import annotations

from pathlib import Path

import yaml

from ubot5_sim.pybullet_world import WallSegment, WorldError


def load_maze_segments(path: str | Path) -> list[WallSegment]:
    """Wall segments of a maze file; raises WorldError with the reason when it is malformed."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise WorldError(f"cannot read maze file {path}: {exc}") from exc
    walls = (data or {}).get("walls")
    if not isinstance(walls, list) or not walls:
        raise WorldError(f"{path}: expected a non-empty 'walls' list of [x0, y0, x1, y1]")
    segments = []
    for i, wall in enumerate(walls):
        if not isinstance(wall, list | tuple) or len(wall) != 4:
            raise WorldError(f"{path}: wall {i} is not [x0, y0, x1, y1]")
        try:
            segments.append(WallSegment(*(float(v) for v in wall)))
        except (TypeError, ValueError) as exc:
            raise WorldError(f"{path}: wall {i} has a non-numeric value") from exc
    return segments
