"""The BWF singles court in the world frame of the training data, and return judging.

Placement (world frame, z up, floor at z = 0): our robot plays near the origin and faces +x,
the net is the plane ``x = NET_X = 3.35`` m, the court runs along x and is centred on y = 0.

    our half       x in [-3.35, 3.35]   (rear line at -3.35)
    their half     x in [ 3.35, 10.05]  (rear line at 10.05)
    singles width  |y| <= 2.59          (5.18 m); net posts on the doubles sidelines |y| = 3.05

So the hitting box (x in [-0.8, 0.8]) sits in the middle of our half and the training launches
(x in [5, 8], flying towards -x) come from their half, over the net. 3.35 m is half of a half
court: a second robot mirrored at x = 6.70 (facing -x) stands as far from the net as ours, at
the centre of the launch region, which is what the two-robot rally needs.

Net: 1.524 m high at the centre and 1.55 m at the posts (BWF Laws of Badminton, Law 1); the sag between is
modelled as a parabola in y. Lines are part of the area they bound (a shuttle on a line is in).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from badminton_rl.shuttle.dynamics import DEFAULT_L
from badminton_rl.shuttle.impact import plane_crossing, predict_landing

__all__ = [
    "COURT_LENGTH",
    "DOUBLES_WIDTH",
    "NET_HEIGHT_CENTRE",
    "NET_HEIGHT_POST",
    "NET_X",
    "SINGLES_WIDTH",
    "Court",
    "ReturnJudgement",
]

COURT_LENGTH = 13.40  # m, baseline to baseline
SINGLES_WIDTH = 5.18  # m, between the singles sidelines
DOUBLES_WIDTH = 6.10  # m, the posts stand on the doubles sidelines
NET_HEIGHT_CENTRE = 1.524  # m
NET_HEIGHT_POST = 1.55  # m
NET_X = COURT_LENGTH / 4  # 3.35 m: x = 0 is the middle of our half


@dataclass
class ReturnJudgement:
    """Outcome of returned flights, one entry per flight."""

    cleared_net: torch.Tensor  # (n,) bool: crossed the net plane above the net, between posts
    landed_in: torch.Tensor  # (n,) bool: first touched the floor inside the target half
    landing_pos: torch.Tensor  # (n, 3) m, world (z = 0 where it landed)
    landing_time: torch.Tensor  # (n,) s after the hit, NaN if it never landed
    good: torch.Tensor  # (n,) bool: cleared_net & landed_in


@dataclass(frozen=True)
class Court:
    """A singles court whose net is the plane ``x = net_x``; our half is ``x < net_x``."""

    net_x: float = NET_X
    length: float = COURT_LENGTH
    width: float = SINGLES_WIDTH
    post_y: float = DOUBLES_WIDTH / 2
    net_height_centre: float = NET_HEIGHT_CENTRE
    net_height_post: float = NET_HEIGHT_POST

    def half_bounds(self, side: str) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) in m of ``side`` = "ours" (x < net) or "theirs"."""
        half = self.length / 2
        if side == "ours":
            x0, x1 = self.net_x - half, self.net_x
        elif side == "theirs":
            x0, x1 = self.net_x, self.net_x + half
        else:
            raise ValueError(f"side must be 'ours' or 'theirs', got {side!r}")
        return x0, x1, -self.width / 2, self.width / 2

    def net_height(self, y: torch.Tensor) -> torch.Tensor:
        """Height (m) of the net's top at lateral position ``y`` (m); posts' height beyond."""
        r = (y.abs() / self.post_y).clamp(max=1.0)
        return self.net_height_centre + (self.net_height_post - self.net_height_centre) * r * r

    def is_in(self, xy: torch.Tensor, side: str = "theirs") -> torch.Tensor:
        """Whether floor points ``xy`` ((..., 2) or (..., 3), m) lie in ``side`` (lines in)."""
        x0, x1, y0, y1 = self.half_bounds(side)
        x, y = xy[..., 0], xy[..., 1]
        return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)

    def cleared_net(self, pos: torch.Tensor, vel: torch.Tensor,
                    L: float | torch.Tensor = DEFAULT_L, dt: float = 0.01) -> torch.Tensor:
        """Whether flights from ``pos``, ``vel`` ((n, 3)) pass over the net (between the posts).

        A flight crosses the net plane in the direction of its x-velocity (x is monotonic);
        one that never reaches the plane (too short, or moving away) has not cleared it.
        """
        direction = torch.where(vel[:, 0] >= 0, 1.0, -1.0).to(pos.dtype)
        c = plane_crossing(pos, vel, axis=0, level=self.net_x, direction=direction, L=L, dt=dt)
        y, z = c.pos[:, 1], c.pos[:, 2]
        return c.found & (z > self.net_height(y)) & (y.abs() <= self.post_y)

    def judge_return(self, pos: torch.Tensor, vel: torch.Tensor,
                     L: float | torch.Tensor = DEFAULT_L, side: str = "theirs",
                     dt: float = 0.01) -> ReturnJudgement:
        """Judge shuttles leaving the racket at ``pos`` with ``vel`` (e.g. ``outgoing_velocity``)
        against the target half ``side``; the flight ignores the net (a net hit is a fault
        anyway)."""
        land = predict_landing(pos, vel, L=L, dt=dt)
        cleared = self.cleared_net(pos, vel, L=L, dt=dt)
        landed_in = land.found & self.is_in(land.pos, side)
        return ReturnJudgement(cleared_net=cleared, landed_in=landed_in, landing_pos=land.pos,
                               landing_time=land.time, good=cleared & landed_in)
