"""Domain randomisation (the paper's Table IV), each part switchable in config.

Per-world model fields are written in place into the simulator's batched model arrays when a
world resets; pushes perturb the base velocity every ``push_interval_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from badminton_rl.sim.simulator import BatchedSim


@dataclass
class DomainRandConfig:
    friction: bool = True
    friction_range: tuple[float, float] = (0.5, 1.0)  # sliding friction of floor-touching geoms
    push: bool = True
    push_interval_s: float = 5.0
    max_push_vel_xy: float = 0.5  # m/s added to the base velocity
    max_push_ang_vel: float = 0.5  # rad/s added to the base angular velocity
    base_com: bool = True
    base_com_range: tuple[float, float] = (-0.08, 0.08)  # m, each axis, pelvis COM offset
    joint_friction: bool = True
    joint_friction_range: tuple[float, float] = (0.01, 1.0)  # N*m, dof frictionloss
    added_inertia: bool = True
    added_inertia_range: tuple[float, float] = (0.01, 0.1)  # kg*m^2 added to the torso diagonal
    inertia_body: str = "torso"  # link that gets the added inertia (the paper names none)

    def validate(self, where: str = "env.domain_rand") -> None:
        for name in ("friction_range", "base_com_range", "joint_friction_range",
                     "added_inertia_range"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ValueError(f"{where}.{name}: low {lo} > high {hi}")
        if self.push_interval_s <= 0:
            raise ValueError(f"{where}.push_interval_s must be > 0")

    @staticmethod
    def model_fields() -> list[str]:
        return ["geom_friction", "body_ipos", "body_inertia", "dof_frictionloss"]


def _uniform(shape, lo, hi, device, generator):
    return torch.rand(shape, device=device, generator=generator) * (hi - lo) + lo


class DomainRandomizer:
    """Writes randomised per-world parameters; keeps the nominal values to start from."""

    def __init__(self, sim: BatchedSim, cfg: DomainRandConfig, base_body: str,
                 joint_dof_ids: torch.Tensor, enabled: bool):
        cfg.validate()
        self.sim, self.cfg, self.enabled = sim, cfg, enabled
        self.dev = sim.torch_device
        self.base_id = sim.body_id(base_body)
        self.inertia_id = sim.body_id(cfg.inertia_body)
        self.dof_ids = joint_dof_ids
        self.fields = {}
        for name in DomainRandConfig.model_fields():
            if name in sim.cfg.randomize_fields:
                view = sim.model_field(name)
                self.fields[name] = (view, view[0].clone())
        self.push_steps = max(1, round(cfg.push_interval_s / sim.cfg.control_dt))

    def sample(self, mask: torch.Tensor, generator: torch.Generator | None = None) -> None:
        """New parameters for the masked worlds (nominal ones when randomisation is off)."""
        c, n, dev = self.cfg, self.sim.nworld, self.dev
        for name, (view, nominal) in self.fields.items():
            value = nominal.expand_as(view).clone()
            if self.enabled:
                if name == "geom_friction" and c.friction:
                    value[..., 0] = _uniform((n, 1), *c.friction_range, dev, generator)
                elif name == "body_ipos" and c.base_com:
                    value[:, self.base_id] += _uniform((n, 3), *c.base_com_range, dev, generator)
                elif name == "body_inertia" and c.added_inertia:
                    value[:, self.inertia_id] += _uniform((n, 1), *c.added_inertia_range, dev,
                                                          generator)
                elif name == "dof_frictionloss" and c.joint_friction:
                    value[:, self.dof_ids] = _uniform((n, len(self.dof_ids)),
                                                      *c.joint_friction_range, dev, generator)
            m = mask.view((n,) + (1,) * (view.dim() - 1))
            view.copy_(torch.where(m, value, view))

    def push(self, step: torch.Tensor, generator: torch.Generator | None = None) -> None:
        """Every ``push_interval_s`` of each world's episode, kick its base velocity."""
        if not (self.enabled and self.cfg.push):
            return
        due = ((step % self.push_steps) == 0) & (step > 0)
        n, dev, c = self.sim.nworld, self.dev, self.cfg
        kick = torch.zeros(n, 6, device=dev)
        kick[:, :2] = _uniform((n, 2), -c.max_push_vel_xy, c.max_push_vel_xy, dev, generator)
        kick[:, 3:6] = _uniform((n, 3), -c.max_push_ang_vel, c.max_push_ang_vel, dev, generator)
        self.sim.qvel[:, :6] += kick * due.unsqueeze(-1)

    def current(self) -> dict[str, torch.Tensor]:
        """Per-world values now (for tests and logging)."""
        out = {}
        if "geom_friction" in self.fields:
            out["friction"] = self.fields["geom_friction"][0][:, :, 0]
        if "body_ipos" in self.fields:
            view, nom = self.fields["body_ipos"]
            out["base_com_offset"] = view[:, self.base_id] - nom[self.base_id]
        if "body_inertia" in self.fields:
            view, nom = self.fields["body_inertia"]
            out["added_inertia"] = view[:, self.inertia_id] - nom[self.inertia_id]
        if "dof_frictionloss" in self.fields:
            out["joint_friction"] = self.fields["dof_frictionloss"][0][:, self.dof_ids]
        return out
