from itertools import pairwise

import numpy as np
from PIL import Image

from hmapsearch import cross
from hmapsearch.viz import plot
from hmapsearch.viz.animation import animation_frames, gif_palette, settle_layout, write_gif


def _search(n=6):
    """A small search: a density that moves east along the road, one vehicle flying north."""
    h = cross(20, 1)
    xs = np.arange(20)
    dens = [np.tile(np.exp(-0.5 * (xs - 4 - 2 * k) ** 2), (20, 1)) * (h.values > 0) + 1e-9
            for k in range(n)]
    paths = np.array([[[2 + k, 3], [15, 15]] for k in range(n)])
    target = np.column_stack([4.5 + 2 * np.arange(n), np.full(n, 10.5)])
    return h, dens, paths, target, {"steps": [5 * k for k in range(n)],
                                    "modes": ["converging", "drive"],
                                    "detection": (15, (10.5, 10.5))}


def test_frames_are_pixel_for_pixel_a_full_redraw_of_each_step():
    h, dens, paths, target, kw = _search()
    fig, update = plot.search_animation(h, dens, paths, target, **kw)
    fast = list(animation_frames(fig, update, len(dens)))
    plot.pyplot().close(fig)
    assert len(fast) == len(dens)
    ref, ref_update = plot.search_animation(h, dens, paths, target, **kw)
    for i in range(len(dens)):
        ref_update(i)
        settle_layout(ref)  # drawn whole, as often as its layout takes to settle
        want = plot.canvas_rgb(ref)
        assert np.array_equal(fast[i], want), i
    plot.pyplot().close(ref)


def test_the_gif_has_one_frame_per_step_and_they_change_as_the_search_goes_on(tmp_path):
    h, dens, paths, target, kw = _search()
    fig, update = plot.search_animation(h, dens, paths, target, **kw)
    drawn = list(animation_frames(fig, update, len(dens)))
    plot.pyplot().close(fig)
    out = plot.animate_search(h, dens, paths, target, tmp_path / "s.gif", **kw)
    with Image.open(out) as gif:
        assert gif.n_frames == len(dens)
        frames = []
        for k in range(gif.n_frames):
            gif.seek(k)
            frames.append(np.asarray(gif.convert("RGB")).astype(int))
    for a, b in pairwise(frames):
        assert np.abs(a - b).max(axis=2).astype(bool).sum() > 100  # the density, the markers
    for got, want in zip(frames, drawn, strict=True):
        assert np.abs(got - want).mean() < 0.5  # one palette, nearest colours: as drawn
    assert not np.array_equal(frames[0][:, :, 0], frames[-1][:, :, 0])


def test_the_palette_keeps_a_rare_colour_of_its_own_and_merges_near_shades():
    frame = np.full((40, 40, 3), 255, dtype=np.uint8)
    frame[:20] = (200, 10, 10)         # frequent
    frame[20:22, :10] = (202, 12, 11)  # a shade 2 levels off: merged into the red
    frame[30, 30] = (250, 250, 0)      # one yellow pixel: its own entry
    pal = {tuple(c) for c in gif_palette([frame], size=3)}
    assert pal == {(255, 255, 255), (200, 10, 10), (250, 250, 0)}


def test_write_gif_maps_every_pixel_to_its_nearest_palette_colour(tmp_path):
    frame = np.zeros((4, 4, 3), dtype=np.uint8)
    frame[:, :2] = (0, 0, 255)
    frame[0, 0] = (1, 1, 253)  # merged into the blue (no entry of its own): drawn blue
    with Image.open(write_gif([frame, frame[::-1]], tmp_path / "a.gif")) as gif:
        first = np.asarray(gif.convert("RGB"))
    assert tuple(first[0, 0]) == (0, 0, 255)
    assert (first[:, 2:] == 0).all()
