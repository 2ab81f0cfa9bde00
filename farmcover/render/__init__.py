"""Pictures of the simulation: RGB frames and GIFs (the core never imports this package)."""

from __future__ import annotations

from farmcover.render.frames import PALETTE, render_rgb, save_gif

__all__ = ["PALETTE", "render_rgb", "save_gif"]
