"""A bridge span: several truss panels of flat bars, longer than one camera view, in two parts.

Each panel has two chords (along x), transverse members at its panel points and one diagonal.
The span is split at a panel point into two parts; the second part lies `step_m` higher (a
splice on a raised bearing), so a robot inspecting the span must jump where the members change
height. Each part is a flat-bar truss with its own exact truth (scenes.flat_bars); the scene's
truth holds both, and `extras["parts"]` says which members belong to which part.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ara_sim import ConfigError
from scenes.flat_bars import BarRect, Range, _draw, truth_from_bars
from scenes.truth import SceneTruth
from scenes.world import SceneSpec, StaticPiece, yaw_quat


@dataclass(frozen=True)
class BridgeParams:
    panels: tuple[int, int] = (3, 4)
    panel_length_m: Range = (1.2, 1.6)
    width_m: Range = (1.0, 1.3)  # chord centre to chord centre
    chord_width_m: float = 0.3
    member_width_m: float = 0.26
    thickness_m: Range = (0.012, 0.02)
    step_m: float = 0.07
    splice_gap_m: float = 0.02

    def validate(self) -> None:
        lo, hi = self.panels
        if not (2 <= lo <= hi <= 8):
            raise ConfigError(f"panels={self.panels!r} out of range [2, 8]")
        if not (0.0 <= self.step_m <= 0.15):
            raise ConfigError(f"step_m={self.step_m} out of range [0, 0.15]")
        # a panel holds the robot lined up before a splice (0.8 m short of it, 1.3 m long)
        for name, value, lo, hi in (
            ("panel_length_m", self.panel_length_m, 1.2, 3.0),
            ("width_m", self.width_m, 0.8, 2.0),
        ):
            vals = value if isinstance(value, tuple) else (value, value)
            if not (lo <= vals[0] <= vals[1] <= hi):
                raise ConfigError(f"{name}={value!r} out of range [{lo}, {hi}]")
        if not (0.0 <= self.splice_gap_m <= 0.05):
            raise ConfigError(f"splice_gap_m={self.splice_gap_m} out of range [0, 0.05]")


def _part_bars(
    x0: float, x1s: list[float], width: float, p: BridgeParams, flip: bool
) -> list[BarRect]:
    """Chords, transverse members and diagonals of consecutive panels starting at x0."""
    xs = [x0, *x1s]
    h = width / 2
    cw, mw = p.chord_width_m, p.member_width_m
    bars = [
        BarRect(np.array([xs[0], -h]), np.array([xs[-1], -h]), cw, ext0=mw / 2, ext1=mw / 2),
        BarRect(np.array([xs[0], h]), np.array([xs[-1], h]), cw, ext0=mw / 2, ext1=mw / 2),
    ]
    for x in xs:
        bars.append(BarRect(np.array([x, -h]), np.array([x, h]), mw, ext0=cw / 2, ext1=cw / 2))
    for i in range(len(xs) - 1):
        up = (i % 2 == 0) != flip
        a, b = (
            (np.array([xs[i], -h]), np.array([xs[i + 1], h]))
            if up
            else (np.array([xs[i], h]), np.array([xs[i + 1], -h]))
        )
        bars.append(BarRect(a, b, mw))
    return bars


def build_bridge(seed: int, params: BridgeParams | None = None) -> SceneSpec:
    if seed < 0:
        raise ConfigError(f"seed must be non-negative, got {seed}")
    params = params or BridgeParams()
    params.validate()
    rng = np.random.default_rng([seed, 0xB71])
    n = int(rng.integers(params.panels[0], params.panels[1] + 1))
    lengths = [_draw(rng, params.panel_length_m) for _ in range(n)]
    width = _draw(rng, params.width_m)
    t = _draw(rng, params.thickness_m)
    split = n // 2 if n > 2 else 1
    xs = np.concatenate([[0.0], np.cumsum(lengths)])
    gap = params.splice_gap_m + params.member_width_m  # splice: two transverse members apart
    part_x = [xs[: split + 1], xs[split:] + gap]
    tops = [t, t + params.step_m]
    pieces: list[StaticPiece] = []
    truths: list[SceneTruth] = []
    for k, (px, top) in enumerate(zip(part_x, tops, strict=True)):
        bars = _part_bars(float(px[0]), [float(x) for x in px[1:]], width, params, flip=k == 1)
        truths.append(
            truth_from_bars(
                "bridge", seed, bars, t, z_top=top, node_prefix=f"p{k}n", bar_prefix=f"p{k}b"
            )
        )
        for j, bar in enumerate(bars):
            c = bar.centre
            pieces.append(
                StaticPiece(
                    f"part{k}_bar{j}",
                    (float(c[0]), float(c[1]), top - t / 2),
                    quat=yaw_quat(bar.yaw),
                    size=(bar.length / 2, bar.width / 2, t / 2),
                )
            )
        if top - t > 1e-3:  # a non-steel bearing under the raised part, no wider than it
            # (reaching past its end it stood into the other part's last transverse member)
            half = params.member_width_m / 2
            lo, hi = float(px[0]) - half, float(px[-1]) + half
            pieces.append(
                StaticPiece(
                    f"part{k}_bearing",
                    ((lo + hi) / 2, 0.0, (top - t) / 2),
                    size=((hi - lo) / 2, width / 2 + params.chord_width_m / 2, (top - t) / 2),
                    steel=False,
                )
            )
    first = truths[0]
    chord = next(b for b in first.bars if abs(b.p0[1] - b.p1[1]) < 1e-9 and b.p0[1] < 0)
    start = np.asarray(chord.p0 if chord.p0[0] < chord.p1[0] else chord.p1)
    truth = SceneTruth(
        shape="bridge",
        seed=int(seed),
        params={
            "panels": n,
            "panel_lengths_m": lengths,
            "width_m": width,
            "thickness_m": t,
            "step_m": params.step_m,
        },
        steel_surfaces=[s for tr in truths for s in tr.steel_surfaces],
        bars=[b for tr in truths for b in tr.bars],
        cross_areas=[c for tr in truths for c in tr.cross_areas],
        nodes=[nd for tr in truths for nd in tr.nodes],
        edges=[e for tr in truths for e in tr.edges],
        spawn={"pos": [float(start[0]) + 0.65, float(start[1]), tops[0]], "yaw": 0.0},
        extras={
            "parts": [
                {
                    "bars": [b.id for b in tr.bars],
                    "z_top": top,
                    "x_range": [float(px[0]), float(px[-1])],
                }
                for tr, top, px in zip(truths, tops, part_x, strict=True)
            ]
        },
    )
    extent = float(xs[-1] + gap) + 3.0
    return SceneSpec(pieces=pieces, truth=truth, extent_m=extent)
