"""Per-step counters that rewards read but never write (air time, stance time, swing height).

Updated once per control step, before rewards are computed (see STYLE.md: rewards are pure).
"""

from __future__ import annotations

import torch


class FeetTimers:
    """Air/contact phase timers of the feet, ``(N, F)`` tensors in seconds."""

    def __init__(self, num_envs: int, num_feet: int, dt: float, device: torch.device | str):
        z = lambda: torch.zeros(num_envs, num_feet, device=device)
        self.dt = dt
        self.air_time, self.contact_time = z(), z()
        self.last_air_time, self.last_contact_time = z(), z()
        self.swing_peak_height = z()
        self.first_contact = torch.zeros(num_envs, num_feet, dtype=torch.bool, device=device)
        self.prev_contact = torch.ones(num_envs, num_feet, dtype=torch.bool, device=device)

    def update(self, contact: torch.Tensor, foot_height: torch.Tensor) -> None:
        """Advance one control step. ``contact`` bool ``(N, F)``; ``foot_height`` ``(N, F)`` m."""
        touchdown = contact & ~self.prev_contact
        liftoff = ~contact & self.prev_contact
        self.first_contact.copy_(touchdown)
        # a phase that ends this step is remembered for the symmetry and air-time terms
        self.last_air_time.copy_(torch.where(touchdown, self.air_time + self.dt, self.last_air_time))
        self.last_contact_time.copy_(
            torch.where(liftoff, self.contact_time + self.dt, self.last_contact_time))
        self.air_time.copy_(torch.where(contact, 0.0, self.air_time + self.dt))
        self.contact_time.copy_(torch.where(contact, self.contact_time + self.dt, 0.0))
        peak = torch.where(liftoff, foot_height, torch.maximum(self.swing_peak_height, foot_height))
        self.swing_peak_height.copy_(torch.where(contact & ~touchdown, 0.0, peak))
        self.prev_contact.copy_(contact)

    def reset(self, mask: torch.Tensor) -> None:
        m = mask.unsqueeze(-1)
        for t in (self.air_time, self.contact_time, self.last_air_time, self.last_contact_time,
                  self.swing_peak_height):
            t.masked_fill_(m, 0.0)
        self.first_contact.masked_fill_(m, False)
        self.prev_contact.masked_fill_(m, True)
