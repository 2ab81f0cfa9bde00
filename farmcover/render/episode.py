"""Record one episode of a policy or planner as frames (for GIFs)."""

from __future__ import annotations

from typing import Any

import numpy as np

from farmcover.render.frames import render_rgb

#: drone positions kept in each frame's trail
TRAIL_STEPS = 12


def episode_frames(
    scenario: Any, policy: Any, seed: int, scale: int | None = None, max_frames: int = 2000
) -> list[np.ndarray]:
    """Frames of the episode reset with ``seed``, played by ``policy`` (``reset(sim)`` / ``act(sim)``).

    The episode is the one :func:`farmcover.evaluate.rollout` plays as its episode with that seed; the first
    frame is the state after reset, then one frame per step until the episode ends or ``max_frames``.
    """
    from farmcover.sim import Sim

    sim = Sim(scenario, batch_size=1)
    sim.reset(seeds=[int(seed)])
    policy.reset(sim, None)
    trail = [sim.pos[0].copy()]
    frames = [render_rgb(sim, 0, scale=scale)]
    while not sim.done[0] and len(frames) < max_frames:
        sim.step(np.asarray(policy.act(sim), dtype=np.int64).reshape(1, sim.k))
        trail = [*trail[-TRAIL_STEPS:], sim.pos[0].copy()]
        frames.append(render_rgb(sim, 0, scale=scale, trail=np.stack(trail)))
    return frames
