"""Shared pygame drawing for the nonlinear envs (look modelled on Gymnasium's classic-control envs).

pygame is an optional dependency (``pip install 'lqr_gym[render]'``); it is imported only when a frame is
first drawn, and a missing install raises :class:`gymnasium.error.DependencyNotInstalled` with the command
that fixes it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Renderer", "draw_cartpole", "draw_pendulum"]

WHITE = (255, 255, 255)
BLACK = (0, 0, 0)
ROD = (204, 77, 77)
POLE = (202, 152, 101)
AXLE = (129, 132, 203)
CART = (40, 40, 40)
TRACK = (90, 90, 90)
ARROW = (60, 60, 60)
TEXT = (110, 110, 110)


def _pygame() -> Any:
    try:
        import pygame
    except ImportError as exc:
        from gymnasium.error import DependencyNotInstalled

        raise DependencyNotInstalled(
            'pygame is not installed; rendering needs it: pip install "lqr_gym[render]" (or pip install pygame)'
        ) from exc
    return pygame


class RendererOwner:
    """Mixin for envs that draw through a lazily created :class:`Renderer` held in ``self._renderer``.

    Gives them ``close()`` (safe to call twice) and pickling without the pygame surface (a copy makes its own
    on its next ``render()``), so each env file keeps only its drawing code.
    """

    _renderer: Renderer | None = None

    def close(self) -> None:
        """Close the render window or surface, if any (safe to call more than once)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # pygame surfaces do not pickle
        return state


class Renderer:
    """Owns the pygame surface (and window and clock in ``"human"`` mode) of one env.

    Parameters
    ----------
    mode
        ``"human"`` (draw into a window at ``fps``) or ``"rgb_array"`` (return frames).
    width, height
        Frame size in pixels.
    fps
        Frames per second in ``"human"`` mode.
    caption
        Window title.
    """

    def __init__(self, mode: str, width: int, height: int, fps: int, caption: str) -> None:
        self.mode = mode
        self.width = width
        self.height = height
        self.fps = fps
        self.caption = caption
        self._pg: Any = None
        self._screen: Any = None
        self._clock: Any = None
        self._font: Any = None

    def _setup(self) -> None:
        pg = _pygame()
        self._pg = pg
        # only the parts needed (pg.init() would also open the audio mixer)
        if self.mode == "human":
            pg.display.init()
            pg.display.set_caption(self.caption)
            self._screen = pg.display.set_mode((self.width, self.height))
        else:
            self._screen = pg.Surface((self.width, self.height))
        self._clock = pg.time.Clock()
        try:
            pg.font.init()
            self._font = pg.font.Font(None, 20)
        except Exception:  # fonts are decoration only
            self._font = None

    def frame(self, draw: Any, caption_text: str = "") -> NDArray[np.uint8] | None:
        """Clear, call ``draw(pygame, surface)``, then show (human) or return an ``(H, W, 3)`` uint8 frame."""
        if self._screen is None:
            self._setup()
        pg = self._pg
        surf = pg.Surface((self.width, self.height))
        surf.fill(WHITE)
        draw(pg, surf)
        surf = pg.transform.flip(surf, False, True)  # draw with y up, show with y down
        if caption_text and self._font is not None:
            if not pg.font.get_init():  # another renderer's close() shut pygame's font module down
                pg.font.init()
                self._font = pg.font.Font(None, 20)
            surf.blit(self._font.render(caption_text, True, TEXT), (8, 8))
        self._screen.blit(surf, (0, 0))
        if self.mode == "human":
            pg.event.pump()
            self._clock.tick(self.fps)
            pg.display.flip()
            return None
        return np.ascontiguousarray(np.transpose(pg.surfarray.pixels3d(self._screen), (1, 0, 2)), dtype=np.uint8)

    def close(self) -> None:
        """Close the window (if any); safe to call twice. Other renderers keep working."""
        if self._screen is not None and self._pg is not None:
            if self.mode == "human":
                self._pg.display.quit()
            # pygame's font module is shared by every renderer in the process: leave it initialised
        self._screen = None


def _thick_line(
    pg: Any, surf: Any, p0: tuple[float, float], p1: tuple[float, float], width: float, color: tuple[int, int, int]
) -> None:
    """A rod of ``width`` pixels from ``p0`` to ``p1`` with round ends (anti-aliased outline)."""
    from pygame import gfxdraw

    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    length = math.hypot(dx, dy) or 1.0
    nx, ny = -dy / length * width / 2, dx / length * width / 2
    pts = [(p0[0] + nx, p0[1] + ny), (p1[0] + nx, p1[1] + ny), (p1[0] - nx, p1[1] - ny), (p0[0] - nx, p0[1] - ny)]
    ipts = [(round(x), round(y)) for x, y in pts]
    gfxdraw.aapolygon(surf, ipts, color)
    gfxdraw.filled_polygon(surf, ipts, color)
    for p in (p0, p1):
        gfxdraw.aacircle(surf, round(p[0]), round(p[1]), round(width / 2), color)
        gfxdraw.filled_circle(surf, round(p[0]), round(p[1]), round(width / 2), color)


def _torque_arrow(pg: Any, surf: Any, centre: tuple[float, float], radius: float, amount: float) -> None:
    """An arc around ``centre`` whose sweep is ``amount`` ∈ [−1, 1] of 3/4 turn, with an arrowhead.

    Positive ``amount`` is counter-clockwise on screen (y up while drawing).
    """
    if abs(amount) < 1e-3:
        return
    sweep = 1.5 * math.pi * max(-1.0, min(1.0, amount))
    start = math.pi / 2
    n = max(8, int(abs(sweep) * 20))
    pts = [
        (centre[0] + radius * math.cos(start + sweep * i / n), centre[1] + radius * math.sin(start + sweep * i / n))
        for i in range(n + 1)
    ]
    pg.draw.lines(surf, ARROW, False, pts, 4)
    end = start + sweep
    tip = pts[-1]
    direction = math.copysign(1.0, sweep)
    tx, ty = -math.sin(end) * direction, math.cos(end) * direction  # tangent along the motion
    rx, ry = math.cos(end), math.sin(end)
    size = 12.0
    head = [
        (tip[0] + tx * size, tip[1] + ty * size),
        (tip[0] + rx * size * 0.6, tip[1] + ry * size * 0.6),
        (tip[0] - rx * size * 0.6, tip[1] - ry * size * 0.6),
    ]
    pg.draw.polygon(surf, ARROW, head)


def draw_pendulum(pg: Any, surf: Any, theta: float, torque_fraction: float, length: float = 1.0) -> None:
    """Draw a pendulum at angle ``theta`` from upright (positive leaning right) on ``surf`` (y up).

    ``torque_fraction`` in ``[−1, 1]`` draws the applied torque as an arc arrow (positive torque pushes
    ``θ`` up, i.e. clockwise on screen, as gravity's torque does for ``θ > 0``).
    """
    from pygame import gfxdraw

    w, h = surf.get_size()
    scale = min(w, h) / 2.0 / 1.25 / max(length, 1e-9)
    cx, cy = w / 2.0, h / 2.0
    tip = (cx + scale * length * math.sin(theta), cy + scale * length * math.cos(theta))
    _torque_arrow(pg, surf, (cx, cy), 0.28 * min(w, h) / 2.0, -torque_fraction)
    _thick_line(pg, surf, (cx, cy), tip, 0.08 * scale, ROD)
    gfxdraw.aacircle(surf, round(cx), round(cy), round(0.05 * scale), BLACK)
    gfxdraw.filled_circle(surf, round(cx), round(cy), round(0.05 * scale), BLACK)


def draw_cartpole(
    pg: Any,
    surf: Any,
    x: float,
    theta: float,
    force_fraction: float,
    pole_length: float = 1.0,
    view_half_width: float = 2.4,
) -> None:
    """Draw a cart at position ``x`` (m) with its pole at ``theta`` from upright (positive leaning to +x).

    The view is ``2·view_half_width`` metres wide and follows the cart once it leaves the central
    half of the view; tick marks every 0.5 m on the track (a long one at ``x = 0``) show the motion.
    ``force_fraction`` in ``[−1, 1]`` draws the applied force as an arrow.
    """
    from pygame import gfxdraw

    w, h = surf.get_size()
    scale = w / (2.0 * view_half_width)
    margin = 0.5 * view_half_width
    centre = 0.0 if abs(x) <= margin else math.copysign(abs(x) - margin, x)
    track_y = 0.4 * h

    def sx(xm: float) -> float:
        return w / 2.0 + (xm - centre) * scale

    gfxdraw.hline(surf, 0, w, round(track_y), TRACK)
    first = math.floor((centre - view_half_width) / 0.5)
    for i in range(first, first + int(4 * view_half_width) + 3):
        px = round(sx(0.5 * i))
        size = 12 if i == 0 else (7 if i % 2 == 0 else 4)
        pg.draw.line(surf, TRACK, (px, round(track_y)), (px, round(track_y) - size), 1)
    cart_w, cart_h = 0.5 * scale, 0.3 * scale
    cxp = sx(x)
    rect = pg.Rect(round(cxp - cart_w / 2), round(track_y), round(cart_w), round(cart_h))
    pg.draw.rect(surf, CART, rect)
    axle = (cxp, track_y + 0.75 * cart_h)
    tip = (axle[0] + scale * pole_length * math.sin(theta), axle[1] + scale * pole_length * math.cos(theta))
    _thick_line(pg, surf, axle, tip, 0.1 * scale, POLE)
    gfxdraw.aacircle(surf, round(axle[0]), round(axle[1]), round(0.05 * scale), AXLE)
    gfxdraw.filled_circle(surf, round(axle[0]), round(axle[1]), round(0.05 * scale), AXLE)
    f = max(-1.0, min(1.0, force_fraction))
    if abs(f) > 1e-3:
        y = track_y + cart_h / 2
        start = cxp - math.copysign(cart_w / 2, f)
        tail = start - f * 0.6 * scale
        pg.draw.line(surf, ARROW, (round(tail), round(y)), (round(start), round(y)), 4)
        head = [(start, y), (start - math.copysign(12, f), y + 7), (start - math.copysign(12, f), y - 7)]
        pg.draw.polygon(surf, ARROW, head)
