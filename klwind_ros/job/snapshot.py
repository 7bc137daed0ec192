"""A picture of the band and the object: MuJoCo's offscreen rendering of the physics world
where OpenGL is there, a matplotlib 3-D drawing of band and object otherwise (and for the
kinematic world)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def draw_3d(ax, band: np.ndarray, rod: np.ndarray, title: str = '') -> None:
    """Band (blue, closed) and object (red) on a 3-D matplotlib axis, at least 0.4 m
    across, with both in view."""
    loop = np.vstack([band, band[:1]])
    ax.plot(*loop.T, color='tab:blue', lw=1.5, label='band')
    ax.plot(*rod.T, color='tab:red', lw=4, label='object')
    ax.set_box_aspect((1, 1, 1))
    # both in view: a band that fell off the object hangs on the tool, away from it
    both = np.vstack([band, rod])
    centre = 0.5 * (both.min(axis=0) + both.max(axis=0))
    span = max(0.2, 0.55 * float(np.ptp(both, axis=0).max()))
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - span, c + span)
    if title:
        ax.set_title(title, fontsize=9)


def snapshot_image(world, state, lookat=None) -> np.ndarray:
    """An RGB image (h, w, 3) of the world now (the camera at ``lookat``, (3,) m, if given)."""
    render = getattr(world, 'render', None)
    if render is not None:
        try:
            return render(lookat=lookat)
        except RuntimeError:
            pass
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(6.4, 4.8), dpi=100)
    draw_3d(fig.add_subplot(projection='3d'), state.band, state.rod)
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return image


def save_strip(images: list[tuple[str, np.ndarray]], path: Path, title: str = '') -> Path:
    """Images side by side with their captions, as one PNG."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(images), figsize=(3.6 * len(images), 3.2))
    for ax, (caption, image) in zip(np.atleast_1d(axes), images):
        ax.imshow(image)
        ax.set_title(caption, fontsize=9)
        ax.axis('off')
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
