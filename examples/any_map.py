"""Push on a map no policy was trained on: the shipped generalist (one policy trained on
generated maps) tested on your map file, then one push written as a GIF.

    python examples/any_map.py examples/maps/hall.yaml
    python examples/any_map.py examples/maps/nav2/depot.yaml --goal 5 7.5 --episodes 50
    python examples/any_map.py examples/maps/hall.yaml --smoke      # seconds (what the tests run)

The map needs a goal (a ROS map gets one with --goal); the object and robot are the map's own,
or the paper's pallet and robot where a ROS map has none. No training: the DLM of the map is
built (a fraction of a second to a few seconds) and the policy reads its path-length field and
the ranges round the pallet and robot.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dlmkit import load_map
from dlmkit.envs import PusherEnv
from dlmkit.envs.render import record_episode, write_video
from dlmkit.rl import greedy_policy, load_policy

GENERALIST = Path(__file__).resolve().parents[1] / "results" / "generalist" / "policy.pt"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("map", help="map YAML (dlmkit or ROS map_server)")
    ap.add_argument("--goal", type=float, nargs=2, metavar=("X", "Y"), help="goal (m)")
    ap.add_argument("--policy", default=str(GENERALIST), help="policy file (.pt)")
    ap.add_argument("--episodes", type=int, default=20, help="test episodes")
    ap.add_argument("--seed", type=int, default=0, help="seed of the first episode's start")
    ap.add_argument("--gif", default="any_map.gif", help="where the first success is written")
    ap.add_argument("--smoke", action="store_true", help="2 short episodes, no GIF")
    args = ap.parse_args(argv)

    # 1. the map, and the policy with the env settings it was trained with
    m = load_map(args.map, goal=args.goal)
    config, q = load_policy(args.policy)
    env_config = config.env_config()
    if args.smoke:
        env_config = env_config.replace(max_steps=15, step_limit="fixed")
    env = PusherEnv(m, config=env_config, render_mode="rgb_array", render_size=360)
    policy = greedy_policy(q)
    print(f"{m.name}: policy {args.policy} ({env_config.observation} observation)")

    # 2. test episodes from starts anywhere on the map; keep the first success as a GIF
    episodes = 2 if args.smoke else args.episodes
    wins, gif = 0, None
    for k in range(episodes):
        frames, info = record_episode(env, policy, seed=args.seed + k, every=2)
        wins += bool(info["is_success"])
        if info["is_success"] and gif is None:
            gif = frames
        print(
            f"episode {k + 1}: {'success' if info['is_success'] else 'no success'} in "
            f"{info['length']} steps, object pushed {info['object_travel']:.1f} m"
        )
    print(f"{wins}/{episodes} pushed to the goal")
    if gif is not None and not args.smoke:
        write_video(gif, Path(args.gif), 1.0 / (2 * env_config.control_period))
        print(f"wrote {args.gif}")


if __name__ == "__main__":
    main()
