"""Time the rendering of a 20-step episode GIF: ``python benchmarks/render_gif.py [--kitchen K] [--repeat N]``.

Prints the frame size, then the best and median wall time over the repeats for the three parts:
rendering the 21 captioned frames (TinyRenderer camera view plus top-down view), encoding the GIF, and
both together. The env steps between frames are not timed.
"""

from __future__ import annotations

import argparse
import statistics
import time

from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.episodes.pictures import caption_lines
from kitchen_sim.episodes.run import random_policy
from kitchen_sim.media.render import FrameRenderer, encode_gif

STEPS = 20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kitchen", default="fridge-apple")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-top-down", action="store_true")
    args = parser.parse_args()
    env = KitchenEnv(args.kitchen)
    render_times, encode_times = [], []
    for _ in range(args.repeat):
        policy = random_policy(0)
        renderer = FrameRenderer(env.world, top_down=not args.no_top_down)
        obs, _ = env.reset(seed=0)
        rendering = 0.0
        frames = []
        for t in range(STEPS + 1):
            if t:
                obs, reward, terminated, _, info = env.step(policy(obs))
                record = {**info, "reward": reward, "terminated": terminated}
            start = time.perf_counter()
            frames.append(renderer.frame(caption_lines(args.kitchen, t, record if t else None, 0.0, env.task)))
            rendering += time.perf_counter() - start
        start = time.perf_counter()
        data = encode_gif(frames)
        encode_times.append(time.perf_counter() - start)
        render_times.append(rendering)
    totals = [r + e for r, e in zip(render_times, encode_times, strict=True)]
    height, width = frames[0].shape[:2]
    print(f"kitchen {args.kitchen}: {len(frames)} frames of {width}x{height} px, GIF {len(data) / 1024:.0f} KiB")
    for label, values in (("render frames", render_times), ("encode GIF", encode_times), ("total", totals)):
        print(f"{label:<14} best {min(values):.3f} s   median {statistics.median(values):.3f} s")


if __name__ == "__main__":
    main()
