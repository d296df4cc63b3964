"""The robot software's own safety guard: every command passes through it before it is sent.

Checked every control tick against the latest observation (issue 5's invariants):

- `both_released`: a command that releases both arrays;
- `release_unconfirmed`: releasing an array while the other foot's array is not touched *and*
  confirmed (gap sensor at contact and contact force present);
- `unsupported`: keeping an array released while the other one is not commanded touched, or
  letting a touched array go (to untouched or released) while the other foot is not holding
  on: neither adhered (touched and confirmed) nor on its wheels at the steel in mobile mode;
- `wheels_outside_mobile`: wheel speeds while an array is commanded out of untouched mode;
- `joint_limits`: joint targets outside the joint ranges;
- `link_lost`: any motion while the backend reports its link lost (safe hold);
- `off_steel`: driving while a foot's gap sensor no longer sees steel within reach.

A violating command is never sent: the guard sends the nearest safe one instead (the array
keeps its current mode, wheels stop, targets are clipped) and counts the violation; with
`strict=True` it raises `SafetyViolation` instead, which the tests use.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from controllers.hardware import Command, MagnetMode, Observation
from perception.errors import AraError

T, U, R = MagnetMode.TOUCHED, MagnetMode.UNTOUCHED, MagnetMode.RELEASED


class SafetyViolation(AraError):
    """A command broke one of the robot's safety invariants."""


@dataclass(frozen=True)
class GuardConfig:
    confirm_force_n: float = 300.0
    confirm_gap_m: float = 0.0025
    steel_gap_m: float = 0.01  # mobile mode: a gap beyond this means the foot is off the steel
    joint_range: tuple[tuple[float, float], ...] = (
        (-2.97, 2.97),
        (-2.1, 2.1),
        (-2.97, 2.97),
        (-2.97, 2.97),
        (-2.1, 2.1),
        (-2.97, 2.97),
    )

    def __post_init__(self) -> None:
        # plain tuples all the way down: the guard makes its bounds once per config, which
        # holds only while no one can change a range in place
        ranges = tuple((float(lo), float(hi)) for lo, hi in self.joint_range)
        object.__setattr__(self, "joint_range", ranges)


def confirmed(obs: Observation, foot: int, cfg: GuardConfig) -> bool:
    """Foot `foot`'s array is touched and adhered: at contact (the sensor may read up to 2 mm
    below zero when the array presses into the steel), with contact force."""
    f = obs.feet[foot]
    return (
        f.magnet_mode is T
        and -0.002 <= f.gap_m <= cfg.confirm_gap_m
        and f.contact_force_n >= cfg.confirm_force_n
    )


class SafetyGuard:
    def __init__(self, config: GuardConfig | None = None, strict: bool = False):
        self.config = config or GuardConfig()
        self.strict = strict
        self.violations: Counter = Counter()
        self._limits_of: GuardConfig | None = None  # the config `_limits` was made from
        self._limits: tuple[list[float], list[float]] = ([], [])

    def _joint_limits(self) -> tuple[list[float], list[float]]:
        """The joint ranges' lower and upper bounds as lists (made once per config)."""
        if self._limits_of is not self.config:
            self._limits_of = self.config
            ranges = self.config.joint_range
            self._limits = ([r[0] for r in ranges], [r[1] for r in ranges])
        return self._limits

    @property
    def total(self) -> int:
        return int(sum(self.violations.values()))

    def _flag(self, kind: str) -> None:
        self.violations[kind] += 1
        if self.strict:
            raise SafetyViolation(kind)

    def filter(self, obs: Observation, cmd: Command) -> Command:
        """The command to send: `cmd` itself if it is safe, else its nearest safe version."""
        cfg = self.config
        current = tuple(f.magnet_mode for f in obs.feet)
        modes = list(cmd.magnet_modes)
        wheels = cmd.wheel_speed_rad_s
        target = cmd.joint_target_rad
        moving = any(abs(w) > 1e-9 for w in wheels)

        if not obs.link_ok:
            if moving or any(m is R and c is not R for m, c in zip(modes, current, strict=True)):
                self._flag("link_lost")
            hold = list(current) if current != (R, R) else [T, T]  # never both released
            for k in (0, 1):
                if hold[k] is R:
                    hold[1 - k] = T  # the foot that holds on clamps
            return Command(magnet_modes=(hold[0], hold[1]))  # wheels stopped, magnets held

        if modes[0] is R and modes[1] is R:
            self._flag("both_released")
            modes = [c if c is not R else T for c in current] if current != (R, R) else [T, T]
        for k in (0, 1):
            if modes[k] is R and current[k] is not R and not confirmed(obs, 1 - k, cfg):
                self._flag("release_unconfirmed")
                modes[k] = current[k]
            if modes[k] is R and modes[1 - k] is not T:
                self._flag("unsupported")  # a foot off its magnets: the other must hold on
                modes[1 - k] = T
        for k in (0, 1):
            j = 1 - k
            # the other foot holds on: adhered (and not being released), or on its wheels in
            # mobile mode (untouched, staying so, at the steel); a touched array in the air or
            # not yet adhered is no hold
            holding = (confirmed(obs, j, cfg) and modes[j] is not R) or (
                current[j] is U and modes[j] is U and obs.feet[j].gap_m <= cfg.steel_gap_m
            )
            if current[k] is T and modes[k] is not T and not holding:
                self._flag("unsupported")  # the only foot holding on would let go
                modes[k] = T
        if moving and any(m is not U for m in modes):
            self._flag("wheels_outside_mobile")
            wheels, moving = (0.0, 0.0, 0.0, 0.0), False
        # a gap at or just below zero is an array at the steel (pressed or noisy), not off it
        if moving and any(not (f.gap_m <= cfg.steel_gap_m) for f in obs.feet):
            self._flag("off_steel")
            wheels = (0.0, 0.0, 0.0, 0.0)
        if target is not None:
            lo, hi = self._joint_limits()
            if any(q < a or q > b for q, a, b in zip(target, lo, hi, strict=True)):
                self._flag("joint_limits")
                target = tuple(np.clip(np.asarray(target), np.array(lo), np.array(hi)))
        if (
            wheels is cmd.wheel_speed_rad_s
            and target is cmd.joint_target_rad
            and modes[0] is cmd.magnet_modes[0]
            and modes[1] is cmd.magnet_modes[1]
        ):
            return cmd  # safe as it is (a Command is immutable: the same command either way)
        return Command(
            wheel_speed_rad_s=wheels, joint_target_rad=target, magnet_modes=(modes[0], modes[1])
        )


class Guarded:
    """Any controller (`update(obs) -> Command`, `done`) with every command through a guard."""

    def __init__(self, controller, guard: SafetyGuard | None = None):
        self.controller = controller
        self.guard = guard or SafetyGuard()

    @property
    def done(self) -> bool:
        return self.controller.done

    @property
    def wants_depth(self) -> bool:
        return getattr(self.controller, "wants_depth", True)

    def update(self, obs: Observation) -> Command:
        return self.guard.filter(obs, self.controller.update(obs))
