"""Print a stage's reward table: every active term, its weight, weight * dt and parameters.

    .venv/bin/python tools/list_terms.py stage=s2
    .venv/bin/python tools/list_terms.py stage=s3 stage.rewards.swing.weight=2000 --dt 0.02

Arguments are Hydra overrides, as on the training command line. The config is composed from
``conf/train.yaml`` where it exists, otherwise from the stage group alone. The table is built by
the RewardManager itself, so a bad term, weight or parameter fails here exactly as it would at
the start of training; dropped terms (weight null) are not listed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from badminton_rl.rewards import RewardManager, SigmaCurriculum

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def compose_stage(overrides: list[str], config_name: str | None = None) -> Any:
    """The composed ``stage`` node for these overrides."""
    if config_name is None and not (CONF_DIR / "train.yaml").exists():
        # no primary config yet: select the group directly (stage=s2 -> +stage=s2)
        overrides = ["+" + o if o.startswith("stage=") else o for o in overrides]
        if not any(o.startswith("+stage=") for o in overrides):
            overrides = ["+stage=s1", *overrides]
    elif config_name is None:
        config_name = "train"
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name=config_name, overrides=overrides)
    return cfg.stage


def format_table(stage: Any, dt: float) -> str:
    """The table as text (also used by the tests)."""
    manager = RewardManager(stage.rewards, num_envs=1, device="cpu", dt=dt)
    rows = [("term", "group", "kind", "weight", "weight*dt", "params")]
    for name in manager.term_names:
        spec = manager.spec(name)
        params = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                           for k, v in manager.params[name].items())
        rows.append((name, spec.group, spec.kind, f"{manager.weights[name]:g}",
                     f"{manager.scaled_weights[name]:g}", params or "-"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r[:-1], widths)) + "  " + r[-1] for r in rows]
    lines.insert(1, "-" * len(lines[0]))
    title = (f"stage {stage.name}: {len(manager.term_names)} terms, dt = {dt:g} s, "
             f"reward per step = sum weight*dt*term")
    flags = (f"previous = {stage.get('previous')}, domain_rand = {stage.get('domain_rand')}, "
             f"obs_noise = {stage.get('obs_noise')}")
    head = [title, flags]
    curriculum = SigmaCurriculum.from_stage(stage)
    if curriculum is not None:
        c = curriculum.cfg
        head.append(f"curriculum: {c.term} {c.mode} {c.schedule}, sigma_p {c.sigma_p[0]:g} -> "
                    f"{c.sigma_p[1]:g}, sigma_r {c.sigma_r[0]:g} -> {c.sigma_r[1]:g}"
                    + (f", iterations {c.start}..{c.end} of the stage" if c.mode == "iteration"
                       else f", threshold {c.threshold:g}, {c.num_levels} levels"))
    return "\n".join(head + [""] + lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. stage=s2")
    parser.add_argument("--dt", type=float, default=0.02, help="control period in s (0.02)")
    parser.add_argument("--config-name", default=None, help="primary config (default: train)")
    parser.add_argument("--yaml", action="store_true", help="also print the composed stage")
    args = parser.parse_args(argv)
    stage = compose_stage(args.overrides, args.config_name)
    print(format_table(stage, args.dt))
    if args.yaml:
        print("\n" + OmegaConf.to_yaml(stage))
    return 0


if __name__ == "__main__":
    sys.exit(main())
