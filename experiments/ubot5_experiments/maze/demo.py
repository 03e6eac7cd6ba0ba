"""`scripts/demo.sh maze`: one random maze (`--seed`) crossed by touch through the full node
graph over DDS (maze/dds_crossing.py), with progress lines, and the Figure 5.3-like picture
saved at the end (`--out`, default results/demo_maze/), with the contact events scored
against the true walls (`maze_seed<N>_contacts.json`)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ubot5_experiments.maze.dds_crossing import (
    FALSE_CONTACT_M,
    ROOT,
    CrossingSettings,
    DdsCrossing,
    crossing_figure,
)

MIN_REAL_TIME_FACTOR = 0.1  # the default wall timeout: the time limit at this pace


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="scripts/demo.sh maze", description=__doc__)
    parser.add_argument("--seed", type=int, default=0, help="maze seed (generate_maze)")
    parser.add_argument("--rtf", type=float, default=1.0,
                        help="the simulator's real-time factor (at most: lockstep slows it)")
    parser.add_argument("--lockstep", type=float, default=0.05,
                        help="simulator lockstep timeout [s] (0: free-running)")
    parser.add_argument("--time-limit", type=float, default=None,
                        help="simulated [s] (default: the maze experiment's, 900 s; 3600 s "
                             "with --careful)")
    parser.add_argument("--wall-timeout", type=float, default=None, metavar="S",
                        help="wall-clock seconds before the demo gives up (default: the time "
                             f"limit at {MIN_REAL_TIME_FACTOR:g} of real time; the graph ran "
                             "at 0.2-0.4 on 2 cores)")
    parser.add_argument("--careful", action="store_true",
                        help="careful exploring: the nodes also take ubot5_planner/config/"
                             "careful_exploring.yaml (the arms sweep, the robot creeps)")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "demo_maze")
    args = parser.parse_args(argv)
    for name in ("time_limit", "wall_timeout"):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            parser.error(f"--{name.replace('_', '-')} takes a number of seconds > 0")
    from ubot5_sim.maze_generator import generate_maze

    maze = generate_maze(args.seed)
    from ubot5_experiments.maze import careful_profile
    from ubot5_experiments.maze_experiment import trial_time_limit_s

    overlay = careful_profile.overlay_path() if args.careful else None
    time_limit_s = trial_time_limit_s(False, args.careful, args.time_limit)
    wall_timeout_s = (args.wall_timeout if args.wall_timeout is not None
                      else time_limit_s / MIN_REAL_TIME_FACTOR)
    print(f"[maze] seed {args.seed}: {maze.cells} x {maze.cells} cells of {maze.pitch_m:.2f} m, "
          f"start {maze.start_m}, goal {maze.goal_m} ({maze.corridor_cells} corridor cells); "
          f"simulator at real-time factor {args.rtf:g}, lockstep {args.lockstep:g} s; limits "
          f"{time_limit_s:g} s simulated, {wall_timeout_s:g} s wall", flush=True)
    settings = CrossingSettings(real_time_factor=args.rtf, lockstep_timeout_s=args.lockstep,
                                time_limit_s=time_limit_s, wall_timeout_s=wall_timeout_s,
                                log_dir=args.out / "logs", overlay_params_file=overlay)

    def progress(text):
        print(text, flush=True)

    result = DdsCrossing(maze, settings, progress=progress).run()
    verdict = ("reached the goal" if result.success
               else f"did not reach the goal ({result.state}; ended by {result.ended_by})")
    figure = crossing_figure(result, maze, args.out / f"maze_seed{args.seed}.png",
                             f"maze seed {args.seed} over DDS: {verdict}\n{result.bumps} bumps, "
                             f"{result.distance_m:.1f} m, {result.time_s:.0f} s simulated")
    print(f"[maze] {verdict}: {result.time_s:.1f} s simulated ({result.wall_time_s:.0f} s wall), "
          f"{result.bumps} bumps, {result.distance_m:.2f} m by odometry, true end "
          f"({result.final_truth_xy[0]:+.2f}, {result.final_truth_xy[1]:+.2f}) m, "
          f"{result.goal_error_m:.2f} m from the goal; {result.message}")
    if any(result.map_to_odom_m):
        print("[maze] the planner's border localization moved odom to "
              f"({result.map_to_odom_m[0]:+.3f}, {result.map_to_odom_m[1]:+.3f}) m in the grid's "
              "frame", flush=True)
    contacts = args.out / f"maze_seed{args.seed}_contacts.json"
    contacts.write_text(json.dumps(result.contacts, indent=1))
    print(f"[maze] {contact_summary(result)} (each: {contacts})")
    print(f"[maze] picture: {figure}; node logs: {args.out / 'logs'}")
    return 0 if result.success else 1


def contact_summary(result) -> str:
    """One line on the crossing's contact events, scored against the true walls."""
    counts = {}
    for contact in result.contacts:
        counts[contact["source"]] = counts.get(contact["source"], 0) + 1
    if not counts:
        return "contact events: none"
    by_source = ", ".join(f"{n} {source}" for source, n in sorted(counts.items()))
    sensed = [c for c in result.contacts if c["source"] in ("deflection", "force")]
    far = result.false_contacts()
    worst = max((c["wall_distance_m"] for c in sensed), default=0.0)
    line = f"contact events: {by_source}"
    if sensed:
        line += (f"; sensed points from the true walls: at most {worst:.3f} m, "
                 f"{len(far)} more than {FALSE_CONTACT_M:g} m off (no wall there)")
    return line


if __name__ == "__main__":
    sys.exit(main())
