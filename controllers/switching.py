"""The switching state machine (thesis Fig. 3.1, 4.1, 5.4): mobile driving, stopping,
inch-worm phases a-f, recovery, all through one safety guard.

- `MOBILE`: follow the current path on wheels; every valid depth frame gives the switching
  decision S = S_pa * S_am * S_hc (`perception.switching`). S true: keep driving. S false on
  `confirm_frames` consecutive frames: the surface ahead is not drivable, go to `STOPPING`.
- `STOPPING`: wheels stopped until the wheels have come to rest, then `INCHWORM`.
- `INCHWORM`: a jump mission (look, plan, jump) runs; its phases are Fig. 5.4's a (clamp the
  base foot), b (lift and carry the first foot), c (touch down on the target), d (release the
  base), e-f (carry and place the second foot). Success: back to `MOBILE` on the new surface.
- `RECOVERY`: a refused or aborted jump: hold still, both feet where they are, and stop.

Frames flagged invalid are never acted on (counted in `frames_rejected`). Every command leaves
through `SafetyGuard.filter`; its violations are counted there.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass

from controllers.hardware import Command, MagnetMode, Observation
from controllers.safety import SafetyGuard

U = MagnetMode.UNTOUCHED


class State(enum.Enum):
    MOBILE = "mobile"
    STOPPING = "stopping"
    INCHWORM = "inchworm"
    RECOVERY = "recovery"
    DONE = "done"


# Fig. 5.4 letters for the jump's phases (controllers.jump_config.Phase values)
FIG_5_4 = {
    "drive": "P_conv",
    "clamp": "a",
    "release": "a",
    "lift": "b",
    "transfer": "b",
    "approach": "b",
    "descend": "c",
    "confirm": "c",
    "mobile": "f",
    "return": "recovery",
}


@dataclass(frozen=True)
class SwitchingConfig:
    confirm_frames: int = 2  # consecutive S = False frames before stopping
    stopped_wheel_rad_s: float = 0.05


class SwitchingController:
    """Robot-software top level for a run: drive, switch, jump, recover.

    `follower` drives (an object with `update(obs) -> Command` and `done`), `decide` maps a
    valid depth frame to S (bool), `make_jump` returns a fresh jump mission (same interface plus
    `outcome` and `jump`).
    """

    def __init__(
        self,
        follower,
        decide: Callable,
        make_jump: Callable,
        guard: SafetyGuard | None = None,
        config: SwitchingConfig | None = None,
    ):
        self.follower = follower
        self.decide = decide
        self.make_jump = make_jump
        self.guard = guard or SafetyGuard()
        self.config = config or SwitchingConfig()
        self.state = State.MOBILE
        self.jump = None
        self.false_frames = 0
        self.frames_rejected = 0
        self.transitions: list[tuple[float, str, str]] = []
        self.jumps_attempted = 0
        self.jumps_succeeded = 0
        self.refused = 0

    @property
    def done(self) -> bool:
        return self.state is State.DONE

    @property
    def phase(self) -> str:
        """The state, with Fig. 5.4's letter while inch-worming."""
        if self.state is State.INCHWORM and getattr(self.jump, "jump", None) is not None:
            return f"inchworm-{FIG_5_4.get(self.jump.jump.phase.value, '?')}"
        return self.state.value

    def _go(self, state: State, obs: Observation, why: str) -> None:
        self.transitions.append((obs.time_s, f"{self.state.value} -> {state.value}", why))
        self.state = state

    def update(self, obs: Observation) -> Command:
        return self.guard.filter(obs, self._decide(obs))

    def _decide(self, obs: Observation) -> Command:
        cfg = self.config
        hold = Command(magnet_modes=tuple(f.magnet_mode for f in obs.feet))
        if self.state is State.MOBILE:
            frame = obs.depth
            if frame is not None and not frame.valid:
                self.frames_rejected += 1
            elif frame is not None:
                self.false_frames = 0 if self.decide(frame) else self.false_frames + 1
            if self.false_frames >= cfg.confirm_frames:
                self._go(State.STOPPING, obs, "S false: surface ahead not drivable")
                return Command(magnet_modes=(U, U))
            if self.follower is None or self.follower.done:
                self._go(State.DONE, obs, "path complete")
                return Command(magnet_modes=(U, U))
            return self.follower.update(obs)
        if self.state is State.STOPPING:
            speeds = [abs(w) for f in obs.feet for w in f.wheel_speed_rad_s]
            if max(speeds) < cfg.stopped_wheel_rad_s:
                self.jump = self.make_jump()
                self.jumps_attempted += 1
                self._go(State.INCHWORM, obs, "stopped: inch-worm")
            return Command(magnet_modes=(U, U))
        if self.state is State.INCHWORM:
            cmd = self.jump.update(obs)
            if self.jump.done:
                outcome = self.jump.outcome
                if outcome == "succeeded":
                    self.jumps_succeeded += 1
                    self.false_frames = 0
                    self._go(State.MOBILE, obs, "jump done: mobile on the new surface")
                    self.follower = None
                else:
                    if outcome == "refused":
                        self.jumps_attempted -= 1
                        self.refused += 1
                    self._go(State.RECOVERY, obs, f"jump {outcome}")
            return cmd
        if self.state is State.RECOVERY:
            self._go(State.DONE, obs, "holding after recovery")
            return hold
        return hold
