"""The switching state machine against random observations (hypothesis, stateful).

Whatever the observations, no command that leaves the controller may break an invariant. The
invariants are checked here by the test's own code, independently of `controllers.safety`.
"""

import numpy as np
from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

from controllers.hardware import Command, DepthFrame, FootState, MagnetMode, Observation
from controllers.safety import GuardConfig, SafetyGuard
from controllers.switching import State, SwitchingController

MODES = list(MagnetMode)
LIMITS = np.array(GuardConfig().joint_range)


class RandomDrive:
    """A follower that asks for anything: random wheels, targets outside the limits."""

    def __init__(self, rng):
        self.rng = rng
        self.done = False

    def update(self, obs):
        w = tuple(self.rng.uniform(-15, 15, 4))
        q = tuple(self.rng.uniform(-4, 4, 6))
        return Command(wheel_speed_rad_s=w, joint_target_rad=q)


class RandomJump:
    """A jump mission that commands random magnet modes, wheels and targets, then ends."""

    def __init__(self, rng):
        self.rng = rng
        self.ticks = 0
        self.jump = None

    @property
    def done(self):
        return self.ticks > 15

    @property
    def outcome(self):
        return ["succeeded", "refused", "aborted"][int(self.rng.integers(3))]

    def update(self, obs):
        self.ticks += 1
        modes = tuple(MODES[int(i)] for i in self.rng.integers(0, 3, 2))
        w = tuple(self.rng.uniform(-5, 5, 4)) if self.rng.random() < 0.5 else (0.0,) * 4
        return Command(
            wheel_speed_rad_s=w,
            joint_target_rad=tuple(self.rng.uniform(-4, 4, 6)),
            magnet_modes=modes,
        )


GUARD = GuardConfig()


def confirmed(obs, k, cfg=GUARD):
    f = obs.feet[k]
    return (
        f.magnet_mode is MagnetMode.TOUCHED
        and -0.002 <= f.gap_m <= cfg.confirm_gap_m
        and f.contact_force_n >= cfg.confirm_force_n
    )


def check(obs: Observation, cmd: Command) -> list[str]:
    broken = []
    modes = cmd.magnet_modes
    current = [f.magnet_mode for f in obs.feet]
    moving = any(abs(w) > 1e-9 for w in cmd.wheel_speed_rad_s)
    if modes == (MagnetMode.RELEASED, MagnetMode.RELEASED):
        broken.append("both released")
    for k in (0, 1):
        if (
            modes[k] is MagnetMode.RELEASED
            and current[k] is not MagnetMode.RELEASED
            and not confirmed(obs, 1 - k)
        ):
            broken.append("released without the other foot confirmed")
        if modes[k] is MagnetMode.RELEASED and modes[1 - k] is not MagnetMode.TOUCHED:
            broken.append("a released foot without the other one touched")
        # issue 5: some array holds on at all times. After the command, foot j holds on if
        # it stays touched and is adhered, or hovers at the steel (untouched, gap within 1 cm)
        # having been either adhered or already on its wheels
        j, f = 1 - k, obs.feet[1 - k]
        after = (modes[j] is MagnetMode.TOUCHED and confirmed(obs, j)) or (
            modes[j] is MagnetMode.UNTOUCHED
            and f.gap_m <= 0.01
            and (current[j] is MagnetMode.UNTOUCHED or confirmed(obs, j))
        )
        if current[k] is MagnetMode.TOUCHED and modes[k] is not MagnetMode.TOUCHED and not after:
            broken.append("the only holding array let go")
    if moving and any(m is not MagnetMode.UNTOUCHED for m in modes):
        broken.append("wheels outside mobile mode")
    if moving and not obs.link_ok:
        broken.append("moving with the link lost")
    if moving and any(not (f.gap_m <= 0.01) for f in obs.feet):  # at or below 0: at the steel
        broken.append("driving off the steel")
    if cmd.joint_target_rad is not None:
        q = np.asarray(cmd.joint_target_rad)
        if np.any(q < LIMITS[:, 0] - 1e-12) or np.any(q > LIMITS[:, 1] + 1e-12):
            broken.append("joint target out of limits")
    return broken


foot = st.builds(
    lambda mode, gap, force, speed: FootState(
        MODES[mode],
        gap,
        force,
        (0.0, 0.0),
        (speed, speed),
        (1.0, 0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
    ),
    st.integers(0, 2),
    st.sampled_from([-1.0, 0.0, 0.0008, 0.002, 0.02, float("inf")]),
    st.sampled_from([0.0, 100.0, 400.0, 1500.0]),
    st.sampled_from([0.0, 0.01, 2.0]),
)


class SwitchingMachine(RuleBasedStateMachine):
    def __init__(self):
        super().__init__()
        self.rng = np.random.default_rng(0)
        self.s_values = []
        self.controller = SwitchingController(
            RandomDrive(self.rng),
            decide=lambda frame: self.s_values.pop() if self.s_values else True,
            make_jump=lambda: RandomJump(self.rng),
            guard=SafetyGuard(),
        )
        self.time = 0.0
        self.broken: list[str] = []

    @rule(
        front=foot,
        rear=foot,
        link=st.booleans(),
        frame=st.sampled_from([None, "valid", "bad"]),
        s=st.booleans(),
    )
    def tick(self, front, rear, link, frame, s):
        self.time += 0.02
        depth = None
        if frame is not None:
            depth = DepthFrame(self.time, np.zeros((0, 3)), np.eye(4), valid=frame == "valid")
            self.s_values.append(s)
        obs = Observation(self.time, (0.0,) * 6, (0.0,) * 6, (front, rear), depth, link_ok=link)
        if self.controller.state is State.DONE:
            self.controller.state = State.MOBILE  # keep exercising every state
            self.controller.follower = RandomDrive(self.rng)
        cmd = self.controller.update(obs)
        self.broken += check(obs, cmd)

    @invariant()
    def nothing_broken(self):
        assert self.broken == []


SwitchingMachine.TestCase.settings = settings(
    max_examples=60, stateful_step_count=40, deadline=None
)
TestSwitching = SwitchingMachine.TestCase


def test_the_guard_really_intervenes():
    # Without the guard these commands would break the invariants: the check above can fail.
    obs = Observation(
        0.0,
        (0.0,) * 6,
        (0.0,) * 6,
        (
            FootState(
                MagnetMode.UNTOUCHED, 0.001, 0.0, (0, 0), (0, 0), (1, 0, 0, 0), (0, 0, 0), (0, 0, 0)
            ),
            FootState(
                MagnetMode.UNTOUCHED, 0.001, 0.0, (0, 0), (0, 0), (1, 0, 0, 0), (0, 0, 0), (0, 0, 0)
            ),
        ),
    )
    raw = Command(
        wheel_speed_rad_s=(1, 1, 1, 1),
        joint_target_rad=(9,) * 6,
        magnet_modes=(MagnetMode.RELEASED, MagnetMode.TOUCHED),
    )
    assert len(check(obs, raw)) >= 3
    guard = SafetyGuard()
    assert check(obs, guard.filter(obs, raw)) == []
    assert guard.violations["release_unconfirmed"] == 1 and guard.violations["joint_limits"] == 1


def _foot(mode, gap_m, force_n):
    return FootState(mode, gap_m, force_n, (0, 0), (0, 0), (1, 0, 0, 0), (0, 0, 0), (0, 0, 0))


def test_the_only_holding_array_may_not_let_go():
    """Front released mid-swing 5 cm off the steel, rear touched and confirmed: a command that
    takes the rear to untouched would leave no array holding; it stays touched."""
    obs = Observation(
        0.0,
        (0.0,) * 6,
        (0.0,) * 6,
        (_foot(MagnetMode.RELEASED, 0.05, 0.0), _foot(MagnetMode.TOUCHED, 0.0, 1500.0)),
    )
    U, T = MagnetMode.UNTOUCHED, MagnetMode.TOUCHED
    for raw_modes in ((U, U), (T, U)):
        raw = Command(magnet_modes=raw_modes)
        assert "the only holding array let go" in check(obs, raw)
        guard = SafetyGuard()
        sent = guard.filter(obs, raw)
        assert sent.magnet_modes[1] is T and check(obs, sent) == []
        assert guard.violations["unsupported"] == 1
    # a rear array touched 8 mm above the face (no force, not confirmed) is no hold either:
    # the confirmed front may not go to hover on it
    air = Observation(
        0.0,
        (0.0,) * 6,
        (0.0,) * 6,
        (_foot(T, 0.0, 1500.0), _foot(T, 0.008, 0.0)),
    )
    raw = Command(magnet_modes=(U, T))
    assert "the only holding array let go" in check(air, raw)
    guard = SafetyGuard()
    assert guard.filter(air, raw).magnet_modes == (T, T) and guard.violations["unsupported"] == 1
    # both feet on the steel, the front confirmed: re-forming mobile mode (both untouched) is fine
    both = Observation(
        0.0,
        (0.0,) * 6,
        (0.0,) * 6,
        (_foot(T, 0.0, 1500.0), _foot(T, 0.0, 1500.0)),
    )
    guard = SafetyGuard(strict=True)
    assert guard.filter(both, Command(magnet_modes=(U, U))).magnet_modes == (U, U)
