"""A ROS map_server map (Nav2's depot) to DLM images, start poses and a few rendered episodes.

python examples/ros_map.py                 # writes depot_dlm.png, depot_dlm_color.png,
                                           # depot_starts.csv and depot_episodes.gif here
python examples/ros_map.py --smoke         # smaller and shorter, seconds
python examples/ros_map.py --map my_map.yaml --goal 3.0 2.5 --out my_map
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from dlmkit import StartSampler, build_dlm, load_map
from dlmkit.envs import PusherEnv
from dlmkit.envs.render import push_policy, record_episode, write_video

DEPOT = Path(__file__).resolve().parent / "maps" / "nav2" / "depot.yaml"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--map", default=str(DEPOT), help="a ROS map_server YAML")
    ap.add_argument("--goal", type=float, nargs=2, default=(5.0, 7.5), metavar=("X", "Y"))
    ap.add_argument("--out", default="depot", help="prefix of the files written")
    ap.add_argument("--smoke", action="store_true", help="smaller and shorter, for the tests")
    args = ap.parse_args(argv)

    # 1. the map: occupancy read as Nav2's map_server reads it; goal, robot and object are ours
    m = load_map(args.map, goal=args.goal, object={"rect": {"size": [1.2, 0.8]}})
    print(f"{m.name}: {len(m.obstacles)} obstacle rectangles from the raster")

    # 2. its difficulty level map, as images (and the arrays, if you want them: dlm.save_npz)
    dlm = build_dlm(m, wall_band=0.3)
    dlm.save_png(f"{args.out}_dlm.png")
    dlm.save_color(f"{args.out}_dlm_color.png", ("ddlm", "bdlm", "total"))
    print(f"{int(dlm.valid.sum())} valid start cells; wrote {args.out}_dlm.png and _color.png")

    # 3. start poses in the easiest fifth of the map (collision-free by FCL)
    sampler = StartSampler(dlm, m, seed=0)
    poses = sampler.sample(0.0, 0.2, n=20 if args.smoke else 200)
    with open(f"{args.out}_starts.csv", "w", newline="") as fh:
        csv.writer(fh).writerows([("x", "y", "yaw"), *poses.round(4).tolist()])
    print(f"wrote {len(poses)} start poses to {args.out}_starts.csv")

    # 4. a few episodes of the scripted pusher from the DLM's starts, drawn over the DLM
    env = PusherEnv(
        m,
        render_mode="rgb_array",
        dlm=dlm,
        render_background=dlm,
        control_period=1.0,
        max_steps=20 if args.smoke else 100,
        robot_side="behind",
        render_size=320,
    )
    frames = []
    for k in range(1 if args.smoke else 3):
        ep, info = record_episode(env, push_policy(env), seed=k, every=2)
        frames += ep
        print(
            f"episode {k + 1}: {'success' if info['is_success'] else 'no success'} "
            f"after {info['steps']} steps"
        )
    write_video(frames, f"{args.out}_episodes.gif", fps=5)
    print(f"wrote {args.out}_episodes.gif ({len(frames)} frames)")


if __name__ == "__main__":
    main()
