"""Batched MuJoCo-Warp simulator: the only module that talks to mujoco_warp.

One :class:`BatchedSim` holds ``nworld`` copies of the robot scene on one Warp device (a CUDA
GPU or Warp's CPU device). It owns

* the model (built once) and the data with per-world ``nconmax`` / ``njmax`` from config;
* the decimated control step: ``decimation`` physics steps of ``dt`` with ``ctrl`` held, the PD
  law being MuJoCo ``position`` actuators (``kp``, ``kv``, ``forcerange`` = torque limits), so
  the 500 Hz loop never leaves the device; on CUDA the whole decimated step is one CUDA graph;
* zero-copy torch views of the state (:attr:`qpos`, :attr:`qvel`, :attr:`ctrl`, sensors, body and
  site poses, velocities, actuator forces): read them freely, write them only in place;
* masked per-world reset to the ``home`` keyframe (plus optional offsets);
* per-world model fields for domain randomisation (:meth:`model_field`);
* overflow accounting: worlds whose contact/constraint buffers overflowed or whose state went
  non-finite are reported by :meth:`invalid_worlds` and counted, never silently ignored.

Sensor values are computed by MuJoCo inside each physics step from the state *before* that
step's integration, i.e. they would lag ``qpos``/``qvel`` by one physics step (2 ms, 1 cm of
racket travel at 5 m/s). With ``refresh`` (default) the decimated step ends with one
``forward`` so that sensors, body and site poses match the state the policy sees; every reset
also refreshes the reset worlds.
"""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import mujoco_warp as mjw
import torch
import warp as wp

from badminton_rl.capture import no_gc_during_capture
from badminton_rl.cfgutil import ConfigError

# Warp prints a banner and one line per compiled module; BADMINTON_RL_WARP_VERBOSE=1 keeps them.
if os.environ.get("BADMINTON_RL_WARP_VERBOSE", "0") != "1":
    wp.config.log_level = wp.LOG_WARNING

__all__ = ["RANDOMIZABLE_FIELDS", "BatchedSim", "SimConfig", "load_mj_model"]

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SCENE = "robots/humanoid21/scene.xml"

# Model fields that may be given one value per world (domain randomisation).
RANDOMIZABLE_FIELDS = ("geom_friction", "body_ipos", "body_inertia", "body_mass",
                       "dof_frictionloss", "dof_damping", "dof_armature")

# Overflow bits that make a world's physics invalid. Hitting the solver's iteration cap or the
# line search's (``ls_iterations``) is reported by MuJoCo-Warp as an overflow bit too, but the
# step still applies the best iterate found and the state stays valid: not counted. (Until
# session 6 the line-search bit counted, and ended ~12 % of the episodes under S3's
# randomisation as invalid: TRAINING.md.)
_SOLVER_CAPS = int(mjw._src.types.OverflowType.ITERATIONS) | int(
    mjw._src.types.OverflowType.LS_ITERATIONS)
_FATAL_OVERFLOW = int(mjw._src.types.OverflowType.ALL) & ~_SOLVER_CAPS


@dataclass
class SimConfig:
    """Simulator settings (``conf/sim/*.yaml``)."""

    scene: str = DEFAULT_SCENE  # MJCF path, absolute or relative to the repo root
    nworld: int = 16
    device: str = "cpu"  # "cpu", "cuda" or "cuda:N"
    dt: float = 0.002  # s, physics step (overrides the MJCF's timestep)
    decimation: int = 10  # physics steps per control step (0.02 s control period)
    nconmax: int = 48  # contacts per world
    njmax: int = 200  # constraint rows per world
    cuda_graph: bool = True  # capture the decimated step as one CUDA graph (CUDA only)
    refresh: bool = True  # recompute kinematics/sensors after the last substep (no 2 ms lag)
    iterations: int | None = None  # solver iterations (None: keep the MJCF's)
    ls_iterations: int | None = None  # line-search iterations (None: keep the MJCF's)
    # MuJoCo-Warp's run_qacc_smooth (experimental there): False starts Newton from the warm start
    # and skips qacc_smooth and the factorisation of M in every substep (an issue-8 candidate)
    run_qacc_smooth: bool = True
    keyframe: str = "home"
    randomize_fields: list[str] = field(default_factory=list)  # per-world model fields

    def validate(self, where: str = "sim") -> None:
        if int(self.nworld) <= 0:
            raise ConfigError(f"{where}.nworld must be a positive number of worlds, got {self.nworld}")
        if self.dt <= 0:
            raise ConfigError(f"{where}.dt must be > 0 s, got {self.dt}")
        if int(self.decimation) < 1:
            raise ConfigError(f"{where}.decimation must be >= 1, got {self.decimation}")
        if self.nconmax < 1 or self.njmax < 1:
            raise ConfigError(f"{where}.nconmax and njmax must be >= 1, got "
                              f"{self.nconmax}, {self.njmax}")
        bad = sorted(set(self.randomize_fields) - set(RANDOMIZABLE_FIELDS))
        if bad:
            raise ConfigError(f"{where}.randomize_fields: unknown field(s) {bad}; "
                              f"valid: {list(RANDOMIZABLE_FIELDS)}")
        if not (self.device == "cpu" or self.device.startswith("cuda")):
            raise ConfigError(f"{where}.device must be 'cpu', 'cuda' or 'cuda:N', got {self.device!r}")

    @property
    def control_dt(self) -> float:
        return self.dt * self.decimation


def resolve_path(path: str | os.PathLike) -> Path:
    p = Path(path)
    return p if p.is_absolute() else REPO_ROOT / p


def load_mj_model(scene: str | os.PathLike) -> mujoco.MjModel:
    """Compile an MJCF file, with an error that names the file and MuJoCo's complaint."""
    path = resolve_path(scene)
    if not path.is_file():
        raise FileNotFoundError(f"MJCF scene not found: {path}")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:  # MuJoCo reports parse/compile errors as ValueError
        raise ValueError(f"MJCF scene {path} does not compile: {exc}") from exc


def _warp_device(device: str) -> str:
    if device.startswith("cuda"):
        if not wp.is_cuda_available():
            raise RuntimeError(f"device {device!r} asked for, but Warp sees no CUDA device; "
                               "use device=cpu")
        return device if ":" in device else "cuda:0"
    return "cpu"


class BatchedSim:
    """``nworld`` Warp-batched MuJoCo worlds of one scene; see the module docstring."""

    def __init__(self, cfg: SimConfig):
        cfg.validate()
        self.cfg = cfg
        self.nworld = int(cfg.nworld)
        self.mjm = load_mj_model(cfg.scene)
        self.mjm.opt.timestep = cfg.dt
        if cfg.iterations is not None:
            self.mjm.opt.iterations = int(cfg.iterations)
        if cfg.ls_iterations is not None:
            self.mjm.opt.ls_iterations = int(cfg.ls_iterations)
        self.key_id = mujoco.mj_name2id(self.mjm, mujoco.mjtObj.mjOBJ_KEY, cfg.keyframe)
        if self.key_id < 0:
            raise ValueError(f"scene {cfg.scene} has no keyframe named {cfg.keyframe!r}")

        wp.init()
        self.wp_device = _warp_device(cfg.device)
        self.torch_device = torch.device(self.wp_device)
        self.is_cuda = self.wp_device.startswith("cuda")
        with wp.ScopedDevice(self.wp_device):
            batch = {name: self.nworld for name in cfg.randomize_fields}
            self.m = mjw.put_model(self.mjm, batch_sizes=batch)
            self.m.opt.warn_overflow = 0  # counted through d.overflow instead of printed
            self.m.opt.run_qacc_smooth = bool(cfg.run_qacc_smooth)
            self.d = mjw.make_data(self.mjm, nworld=self.nworld, nconmax=cfg.nconmax,
                                   njmax=cfg.njmax)
            self._reset_mask_wp = wp.zeros(self.nworld, dtype=bool)
        if self.is_cuda:
            # One stream for torch and warp: torch work and graph launches stay ordered.
            self._stream = torch.cuda.Stream(device=self.torch_device)
            torch.cuda.set_stream(self._stream)
            wp.set_stream(wp.stream_from_torch(self._stream), device=self.wp_device)

        t = wp.to_torch
        d = self.d
        self.qpos, self.qvel, self.ctrl = t(d.qpos), t(d.qvel), t(d.ctrl)
        self.qacc = t(d.qacc)
        self.sensordata = t(d.sensordata)
        self.xpos, self.xquat = t(d.xpos), t(d.xquat)
        self.site_xpos, self.site_xmat = t(d.site_xpos), t(d.site_xmat)
        self.cvel = t(d.cvel)
        self.actuator_force = t(d.actuator_force)
        self.overflow = t(d.overflow)
        self.time = t(d.time)
        # overflow events per bit (a world raising a bit it did not have), tallied on the device
        flags = [f for f in mjw._src.types.OverflowType
                 if f not in (mjw._src.types.OverflowType.NONE, mjw._src.types.OverflowType.ALL)]
        self._ov_names = [f.name for f in flags]
        self._ov_bits = torch.tensor([int(f) for f in flags], dtype=self.overflow.dtype,
                                     device=self.overflow.device)
        self._ov_seen = torch.zeros_like(self.overflow)
        self._ov_events = torch.zeros(len(flags), dtype=torch.long, device=self.overflow.device)
        self._reset_mask = t(self._reset_mask_wp)

        key = self.mjm.key(self.key_id)
        dev = self.torch_device
        self.home_qpos = torch.as_tensor(key.qpos, dtype=torch.float32, device=dev)
        self.home_qvel = torch.as_tensor(key.qvel, dtype=torch.float32, device=dev)
        self.home_ctrl = torch.as_tensor(key.ctrl, dtype=torch.float32, device=dev)
        self._sensor_slices = self._index_sensors()

        self._graph = self._fwd_graph = self._reset_graph = None
        self._warm_and_capture()

    # ----------------------------------------------------------------------------- names
    def _index_sensors(self) -> dict[str, slice]:
        out = {}
        for i in range(self.mjm.nsensor):
            s = self.mjm.sensor(i)
            adr, dim = int(s.adr[0]), int(s.dim[0])
            out[s.name] = slice(adr, adr + dim)
        return out

    def sensor(self, name: str) -> torch.Tensor:
        """Zero-copy ``(nworld, dim)`` view of sensor ``name``."""
        try:
            return self.sensordata[:, self._sensor_slices[name]]
        except KeyError:
            raise KeyError(f"no sensor {name!r}; sensors: {sorted(self._sensor_slices)}") from None

    def _id(self, obj: mujoco.mjtObj, name: str, kind: str) -> int:
        i = mujoco.mj_name2id(self.mjm, obj, name)
        if i < 0:
            raise KeyError(f"no {kind} named {name!r} in {self.cfg.scene}")
        return i

    def body_id(self, name: str) -> int:
        return self._id(mujoco.mjtObj.mjOBJ_BODY, name, "body")

    def site_id(self, name: str) -> int:
        return self._id(mujoco.mjtObj.mjOBJ_SITE, name, "site")

    def geom_id(self, name: str) -> int:
        return self._id(mujoco.mjtObj.mjOBJ_GEOM, name, "geom")

    def joint_ids(self, names: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
        """qpos and dof addresses ``(len(names),)`` of hinge/slide joints, in that order."""
        jid = [self._id(mujoco.mjtObj.mjOBJ_JOINT, n, "joint") for n in names]
        qadr = [int(self.mjm.jnt_qposadr[j]) for j in jid]
        dadr = [int(self.mjm.jnt_dofadr[j]) for j in jid]
        dev = self.torch_device
        return torch.tensor(qadr, device=dev), torch.tensor(dadr, device=dev)

    def actuator_ids(self, names: list[str]) -> torch.Tensor:
        return torch.tensor([self._id(mujoco.mjtObj.mjOBJ_ACTUATOR, n, "actuator") for n in names],
                            device=self.torch_device)

    def model_field(self, name: str) -> torch.Tensor:
        """Zero-copy torch view of a model field; per-world fields are ``(nworld, ...)``.

        Only fields listed in ``SimConfig.randomize_fields`` have a world dimension; writing
        another field changes every world at once.
        """
        try:
            arr = getattr(self.m, name)
        except AttributeError:
            raise KeyError(f"mujoco_warp Model has no field {name!r}") from None
        return wp.to_torch(arr)

    # ----------------------------------------------------------------------------- stepping
    def _physics(self) -> None:
        for _ in range(int(self.cfg.decimation)):
            mjw.step(self.m, self.d)
        if self.cfg.refresh:
            mjw.forward(self.m, self.d)

    def _warm_and_capture(self) -> None:
        # The first call compiles every kernel; CUDA graphs can only be captured after that.
        with wp.ScopedDevice(self.wp_device):
            mjw.step(self.m, self.d)
            mjw.reset_data(self.m, self.d, reset=self._reset_mask_wp)
            if self.is_cuda and self.cfg.cuda_graph:
                with no_gc_during_capture():
                    with wp.ScopedCapture(device=self.wp_device) as cap:
                        self._physics()
                    self._graph = cap.graph
                    with wp.ScopedCapture(device=self.wp_device) as cap:
                        mjw.forward(self.m, self.d)
                    self._fwd_graph = cap.graph
                    with wp.ScopedCapture(device=self.wp_device) as cap:
                        mjw.reset_data(self.m, self.d, reset=self._reset_mask_wp)
                    self._reset_graph = cap.graph
        self.reset(torch.ones(self.nworld, dtype=torch.bool, device=self.torch_device))

    def step(self) -> None:
        """One control step: ``decimation`` physics steps with the current ``ctrl``."""
        with wp.ScopedDevice(self.wp_device):
            if self._graph is not None:
                wp.capture_launch(self._graph)
            else:
                self._physics()

    def synchronize(self) -> None:
        """Wait for the device (for timing)."""
        wp.synchronize_device(self.wp_device)

    def raw_steps_per_s(self, steps: int) -> float:
        """Benchmark: raw ``mujoco_warp.step`` physics steps/s over all worlds (a one-step CUDA
        graph on CUDA, as mujoco_warp's testspeed does). The state moves on; reset after."""
        with wp.ScopedDevice(self.wp_device):
            graph = None
            if self.is_cuda:
                with no_gc_during_capture(), wp.ScopedCapture(device=self.wp_device) as cap:
                    mjw.step(self.m, self.d)
                graph = cap.graph
            run = (lambda: wp.capture_launch(graph)) if graph else (
                lambda: mjw.step(self.m, self.d))
            for _ in range(3):
                run()
            self.synchronize()
            t0 = time.perf_counter()
            for _ in range(steps):
                run()
            self.synchronize()
            return steps * self.nworld / (time.perf_counter() - t0)

    def forward(self) -> None:
        """Recompute derived quantities (kinematics, sensors) for the current state."""
        with wp.ScopedDevice(self.wp_device):
            if self._fwd_graph is not None:
                wp.capture_launch(self._fwd_graph)
            else:
                mjw.forward(self.m, self.d)

    # ----------------------------------------------------------------------------- resets
    def reset(self, mask: torch.Tensor, qpos: torch.Tensor | None = None,
              qvel: torch.Tensor | None = None) -> None:
        """Reset the worlds where ``mask`` (bool ``(nworld,)``) is True; others are untouched.

        Masked worlds go back to the ``home`` keyframe, or to the given full ``qpos``/``qvel``
        rows ``(nworld, nq)``/``(nworld, nv)`` (only masked rows are read); ``ctrl`` is set to the
        keyframe's. Derived quantities are refreshed with :meth:`forward`.
        """
        self.reset_begin(mask)
        self.reset_data()
        self.reset_write(mask, qpos, qvel)
        self.forward()

    # The three pieces of :meth:`reset`, for callers that capture the torch work between the
    # Warp launches as CUDA graphs (``BadmintonEnv`` with ``cuda_graph``): ``reset_begin`` and
    # ``reset_write`` are torch only, ``reset_data`` and ``forward`` are Warp launches only.
    def reset_begin(self, mask: torch.Tensor) -> None:
        """Check and stage the reset mask (torch only)."""
        if mask.shape != (self.nworld,) or mask.dtype != torch.bool:
            raise ValueError(f"reset mask must be bool of shape ({self.nworld},), got "
                             f"{tuple(mask.shape)} {mask.dtype}")
        self._reset_mask.copy_(mask)

    def reset_data(self) -> None:
        """``mujoco_warp.reset_data`` of the staged worlds (Warp only)."""
        with wp.ScopedDevice(self.wp_device):
            if self._reset_graph is not None:
                wp.capture_launch(self._reset_graph)
            else:
                mjw.reset_data(self.m, self.d, reset=self._reset_mask_wp)

    def reset_write(self, mask: torch.Tensor, qpos: torch.Tensor | None = None,
                    qvel: torch.Tensor | None = None) -> None:
        """Write the start state of the masked worlds (torch only); :meth:`forward` follows."""
        m = mask.unsqueeze(-1)
        self.qpos.copy_(torch.where(m, self.home_qpos if qpos is None else qpos, self.qpos))
        self.qvel.copy_(torch.where(m, self.home_qvel if qvel is None else qvel, self.qvel))
        self.ctrl.copy_(torch.where(m, self.home_ctrl, self.ctrl))

    # ----------------------------------------------------------------------------- health
    def invalid_worlds(self) -> torch.Tensor:
        """Bool ``(nworld,)``: a fatal buffer overflow or a non-finite state in that world."""
        bad = (self.overflow & _FATAL_OVERFLOW) != 0
        bad |= ~torch.isfinite(self.qpos).all(-1) | ~torch.isfinite(self.qvel).all(-1)
        return bad

    def tally_overflow(self) -> None:
        """Count the overflow bits raised since the last :meth:`mark_overflow_seen`, per bit
        (device-side, no sync, graph-safe). MuJoCo-Warp's bits stay set until a world's reset,
        and a reset clears them, so call it after the physics and before the resets (a fatal
        bit is counted once, at the step its world is found invalid; a solver cap once per
        episode of its world)."""
        new = self.overflow & ~self._ov_seen
        self._ov_events += ((new.unsqueeze(-1) & self._ov_bits) != 0).sum(0)

    def mark_overflow_seen(self) -> None:
        """After the resets: what is set now (cleared bits of reset worlds) is the baseline."""
        self._ov_seen.copy_(self.overflow)

    def pop_overflow_events(self) -> dict[str, int]:
        """The events counted since the last call, bits that occurred only; one host sync."""
        counts = self._ov_events.tolist()
        self._ov_events.zero_()
        return {name: int(n) for name, n in zip(self._ov_names, counts) if n}

    def overflow_report(self) -> dict[str, int]:
        """Number of worlds with each overflow bit set right now (the bits stay set until the
        world is reset); one host sync: not per step."""
        counts = ((self.overflow.unsqueeze(-1) & self._ov_bits) != 0).sum(0).tolist()
        return dict(zip(self._ov_names, (int(n) for n in counts)))

    @property
    def nq(self) -> int:
        return self.mjm.nq

    @property
    def nv(self) -> int:
        return self.mjm.nv

    @property
    def nu(self) -> int:
        return self.mjm.nu

    def __repr__(self) -> str:  # pragma: no cover - cosmetic
        c = dataclasses.asdict(self.cfg)
        return f"BatchedSim({c}, nq={self.nq}, nv={self.nv}, nu={self.nu})"
