"""`ara-sim scene SHAPE --seed N -o OUT.xml`: export a generated world and its ground truth."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:
    from scenes.catalog import SCENES

    p = sub.add_parser(
        "scene",
        help="export a generated world (MJCF) and its ground truth (JSON)",
        description="Build scene SHAPE from SEED and write OUT.xml (the world with the robot; it "
        "compiles on its own) and OUT.truth.json (steel surfaces, bars, cross areas, "
        f"structure graph). Shapes: {', '.join(SCENES)}.",
    )
    p.add_argument("shape", metavar="SHAPE", help="scene name")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.xml", help="world file to write")
    p.add_argument("--width", type=float, metavar="M", help="flat bars: fix the bar width [m]")
    p.add_argument("--length", type=float, metavar="M", help="flat bars: fix the bar length [m]")
    p.add_argument("--thickness", type=float, metavar="M", help="flat bars: fix the thickness [m]")
    p.add_argument("--no-robot", action="store_true", help="write the world without the robot")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    import mujoco

    from ara_sim import ConfigError
    from ara_sim.cli import print_json
    from ara_sim.outputs import atomic_path, check_writable
    from scenes.catalog import build_scene
    from scenes.flat_bars import FlatBarParams
    from scenes.world import compose, to_xml

    out = check_writable(args.output)
    if out.suffix != ".xml":
        raise ConfigError(f"output must end in .xml, got {args.output!r}")
    truth_path = check_writable(out.with_suffix(".truth.json"))
    flat = None
    overrides = {"width_m": args.width, "length_m": args.length, "thickness_m": args.thickness}
    if any(v is not None for v in overrides.values()):
        flat = replace(FlatBarParams(), **{k: v for k, v in overrides.items() if v is not None})
    spec = build_scene(args.shape, args.seed, flat)
    xml, assets = to_xml(compose(spec, with_robot=not args.no_robot))
    if assets:
        raise ConfigError("scene has external assets; cannot write a single self-contained file")
    mujoco.MjModel.from_xml_string(xml)  # it must compile on its own before we write it
    with atomic_path(out) as tmp_xml, atomic_path(truth_path) as tmp_truth:
        tmp_xml.write_text(xml)
        tmp_truth.write_text(spec.truth.to_json())
    summary = {
        "scene": args.shape,
        "seed": args.seed,
        "xml": str(out),
        "truth": str(truth_path),
        "bars": len(spec.truth.bars),
        "steel_surfaces": len(spec.truth.steel_surfaces),
    }
    if args.json:
        print_json(summary)
    else:
        sys.stdout.write(f"wrote {out} and {truth_path}\n")
    return 0
