"""World composition: a robot tree parsed ahead gives the same world as one parsed on demand."""

from scenes import world
from scenes.catalog import build_scene


def test_a_robot_parsed_ahead_gives_the_same_world_and_is_taken_once():
    specs = [build_scene("random-jump", seed) for seed in (0, 1)]
    on_demand = [world.to_xml(world.compose(spec)) for spec in specs]
    world.parse_robot_ahead()
    world.parse_robot_ahead()  # at most one tree waits
    assert len(world._PARSED_AHEAD) == 1
    ahead = world._PARSED_AHEAD[0]
    first = world.compose(specs[0])
    assert not world._PARSED_AHEAD  # taken by the first world ...
    second = world.compose(specs[1])  # ... the next one parses its own
    assert world.to_xml(first) == on_demand[0]
    assert world.to_xml(second) == on_demand[1]
    assert ahead.parent_model is first  # the tree taken is the one attached in the first world


def test_each_robot_tree_is_its_own():
    world.parse_robot_ahead()
    a, b = world.load_robot(), world.load_robot()
    assert a is not b
    world.compose(build_scene("random-jump", 2)).attach(a)  # attaching one leaves the other free
    assert a.parent_model is not None and b.parent_model is None


def test_world_xml_writes_what_dm_control_writes_for_every_scene():
    # Twin builds its model from world_xml: the robot's share written once, the scene's each time
    from scenes.catalog import SCENES

    for name in SCENES:
        for seed in (0, 3):
            spec = build_scene(name, seed)
            xml, assets = world.world_xml(spec)
            want_xml, want_assets = world.to_xml(world.compose(spec))
            assert xml == want_xml, name
            assert assets.keys() == want_assets.keys()
            assert all(assets[k] == want_assets[k] for k in assets)
    assert len(world._ROBOT_XML) == 1  # written once
