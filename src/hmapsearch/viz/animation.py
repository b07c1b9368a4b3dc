"""Animations drawn fast: frames of a figure in which few artists change, and a GIF of them.

A figure redrawn whole for every frame spends most of its time on what does not change (the
layout, the colour bar, the legend); :func:`animation_frames` lays it out and draws that once.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from hmapsearch.common.outputs import atomic_path


def settle_layout(fig, draws: int = 6) -> None:
    """Draw until the layout engine moves no axes any more (constrained layout takes about
    three draws to settle), at most ``draws`` times."""
    where = None
    for _ in range(draws):
        fig.canvas.draw()
        now = np.array([ax.get_position().bounds for ax in fig.axes])
        if where is not None and np.allclose(now, where, rtol=0, atol=1e-6):  # < 0.001 px
            return
        where = now


def animation_frames(fig, update, frames: int) -> Iterator[np.ndarray]:
    """Frame ``i`` of an animation as an ``(height, width, 3)`` uint8 array, pixel for pixel
    what :func:`canvas_rgb` gives after ``update(i)``, for ``i`` in ``range(frames)``.

    The figure is laid out and drawn once without the artists that change (those ``update``
    returns, all in one axes) and whatever that axes draws above them; each frame restores that
    background and draws only those, in the order :meth:`Axes.draw` uses.
    """
    changing = update(0)
    ax = changing[0].axes
    settle_layout(fig)  # once: no artist that changes moves it
    fig.set_layout_engine("none")
    skip = {ax.patch} | (set() if ax.axison and ax.get_frame_on() else set(ax.spines.values()))
    skip |= set() if ax.axison else {ax.xaxis, ax.yaxis}
    order = sorted((a for a in ax.get_children() if a not in skip), key=lambda a: a.zorder)
    top = order[min(order.index(a) for a in changing):]
    for a in top:
        a.set_animated(True)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    for i in range(frames):
        update(i)
        fig.canvas.restore_region(background)
        for a in top:
            ax.draw_artist(a)
        yield np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def _rgb_codes(rgb: np.ndarray) -> np.ndarray:
    return (rgb[..., 0].astype(np.int32) << 16) | (rgb[..., 1].astype(np.int32) << 8) | rgb[..., 2]


def gif_palette(frames: Sequence[np.ndarray], size: int = 256) -> np.ndarray:
    """``(size, 3)`` colours for every frame: the most frequent colours of a sample of them
    (every frame first and last among it), each kept only where it is more than 4 levels
    from every one kept before, so that a rare colour of its own (a marker) keeps its place
    and the shades of an antialiased edge share one."""
    sample = np.concatenate([_rgb_codes(f).ravel()
                             for f in [*frames[::max(1, len(frames) // 12)], frames[-1]]])
    colours, counts = np.unique(sample, return_counts=True)
    colours = colours[np.argsort(-counts, kind="stable")]
    rgb = np.stack([(colours >> 16) & 255, (colours >> 8) & 255, colours & 255], axis=1)
    kept = [0]
    for i in range(1, len(rgb)):
        if len(kept) == size:
            break
        if np.abs(rgb[kept] - rgb[i]).max(axis=1).min() > 4:
            kept.append(i)
    return rgb[kept]


def write_gif(frames: Sequence[np.ndarray], path: str | Path, fps: int = 10) -> Path:
    """An animated GIF of RGB frames on one palette (:func:`gif_palette`), each pixel the
    nearest colour of it, written atomically."""
    from PIL import Image

    palette = gif_palette(frames)
    lut = np.full(1 << 24, -1, dtype=np.int16)  # colour code -> palette index, filled lazily
    lut[_rgb_codes(palette.astype(np.uint8))] = np.arange(len(palette))
    images = []
    for f in frames:
        codes = _rgb_codes(f)
        new = np.unique(codes[lut[codes] < 0])
        if new.size:
            rgb = np.stack([(new >> 16) & 255, (new >> 8) & 255, new & 255], axis=1)
            lut[new] = ((rgb[:, None, :] - palette[None]) ** 2).sum(axis=2).argmin(axis=1)
        im = Image.fromarray(lut[codes].astype(np.uint8), "P")
        im.putpalette(palette.astype(np.uint8).ravel().tolist())
        images.append(im)
    path = Path(path)
    with atomic_path(path) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=int(1000 / fps), loop=0)
    return path
