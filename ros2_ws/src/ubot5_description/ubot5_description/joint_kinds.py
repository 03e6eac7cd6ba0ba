"""Joint kinds from joint names: `left_arm_tilt_joint` is a "tilt", `right_wheel_joint` a
"wheel"."""

from __future__ import annotations


def joint_kind(joint_name: str, kinds) -> str:
    """The one kind in `kinds` that is an underscore-separated token of `joint_name`.

    Raises ValueError when none or several match.
    """
    tokens = joint_name.split("_")
    matches = [kind for kind in kinds if kind in tokens]
    if len(matches) != 1:
        raise ValueError(
            f"joint '{joint_name}' matches {len(matches)} of the kinds {sorted(kinds)}")
    return matches[0]
