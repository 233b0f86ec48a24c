"""Frames and videos: text on rendered frames, and MP4/GIF writing.

Which OpenGL backend renders the frames is :mod:`gait_env.sim.headless_gl`'s job.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

VIDEO_SUFFIXES: tuple[str, ...] = (".mp4", ".gif")


def annotate(frame: np.ndarray, lines: Sequence[str]) -> np.ndarray:
    """(H, W, 3) uint8 frame with ``lines`` written at its top left on a dark band."""
    from PIL import Image, ImageDraw, ImageFont

    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    font = ImageFont.load_default()
    line_h = 14
    draw.rectangle([0, 0, image.width, 6 + line_h * len(lines)], fill=(0, 0, 0))
    for i, line in enumerate(lines):
        draw.text((6, 3 + line_h * i), line, fill=(255, 255, 255), font=font)
    return np.asarray(image)


def write_video(frames: Sequence[np.ndarray], path: Path, fps: float) -> None:
    """Write ``frames`` (H, W, 3) uint8 as an MP4 (ffmpeg) or GIF, via a temporary file."""
    import imageio.v2 as imageio

    suffix = path.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise ValueError(f"video file must end in {' or '.join(VIDEO_SUFFIXES)}: {path}")
    tmp = path.with_name(f".{path.stem}.tmp{suffix}")
    if suffix == ".mp4":
        with imageio.get_writer(tmp, fps=fps, codec="libx264", macro_block_size=8, quality=7) as writer:
            for frame in frames:
                writer.append_data(frame)
    else:
        imageio.mimsave(tmp, list(frames), duration=1000.0 / fps, loop=0)
    tmp.replace(path)
