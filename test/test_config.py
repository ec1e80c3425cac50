"""Parameter files with several sections: the evaluator's matching is rcl's (DESIGN §6a).

The truth is rclpy itself: the same file given to an rclpy node (`--params-file`, in-process,
its own context) in each namespace. Any disagreement, in either direction, fails.
"""
import pytest
import rclpy
import yaml
from rclpy.context import Context
from rclpy.node import Node

from rotor_dynamics.config import load_parameters, read_parameter_file, section_applies
from rotor_dynamics.core.schema import ParameterError

KEYS = ["/**", "/**/rotor_dynamics", "rotor_dynamics", "/rotor_dynamics",
        "/forward_rotor/rotor_dynamics", "/aft_rotor/rotor_dynamics", "/*/rotor_dynamics",
        "forward_rotor/rotor_dynamics", "/forward_rotor/**", "/*", "/forward_rotor/*",
        "/a/**/rotor_dynamics", "/**/forward_rotor/rotor_dynamics", "/**/*", "**", "*",
        "/a/*/rotor_dynamics", "/**/a/**/rotor_dynamics", "/forward_rotor/other_node"]
NAMESPACES = ["/", "/forward_rotor", "/a/b/forward_rotor", "/a/forward_rotor", "/aft_rotor"]


def _rclpy_overrides(path, namespace):
    """Return the overrides rclpy gives node rotor_dynamics in `namespace` from `path`."""
    ctx = Context()
    rclpy.init(args=["--ros-args", "--params-file", str(path)], context=ctx)
    try:
        node = Node("rotor_dynamics", namespace=namespace, context=ctx)
        try:   # what rcl matched in the file: the overrides the node would declare from
            return {name: par.value for name, par in node._parameter_overrides.items()}
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


@pytest.mark.parametrize("namespace", NAMESPACES)
def test_every_key_matches_as_rclpy(tmp_path, namespace):
    """Check that every key matches as in rclpy.

    One section per key form, each setting its own marker parameter: the set of sections
    applied by rclpy equals the set `section_applies` says, key by key.
    """
    doc = {key: {"ros__parameters": {f"p{i}": i}} for i, key in enumerate(KEYS)}
    path = tmp_path / "keys.yaml"
    path.write_text(yaml.safe_dump(doc))
    ros = {int(name[1:]) for name in _rclpy_overrides(path, namespace)}
    ours = {i for i, key in enumerate(KEYS) if section_applies(key, namespace)}
    assert {KEYS[i] for i in ours} == {KEYS[i] for i in ros}


TANDEM = """
/**:
  ros__parameters:
    num_blades: 3
    radius: 9.0
/forward_rotor/rotor_dynamics:
  ros__parameters:
    rotation_direction: ccw
    hub_frame_id: forward_rotor_hub
    radius: 9.14
/aft_rotor/rotor_dynamics:
  ros__parameters:
    rotation_direction: cw
    hub_frame_id: aft_rotor_hub
/**/rotor_dynamics:
  ros__parameters:
    chord: 0.81
"""


@pytest.mark.parametrize("namespace", ["/forward_rotor", "/aft_rotor", "/"])
def test_tandem_file_gives_each_rotor_its_section(tmp_path, namespace):
    """Check that the tandem file gives each rotor its section.

    A tandem file: each namespace gets its own section plus the shared ones, later sections
    overriding earlier ones, exactly the values rclpy gives the node.
    """
    path = tmp_path / "tandem.yaml"
    path.write_text(TANDEM)
    ours = read_parameter_file(path, namespace=namespace)
    assert ours == _rclpy_overrides(path, namespace)
    expected = {"/forward_rotor": ("ccw", "forward_rotor_hub", 9.14),
                "/aft_rotor": ("cw", "aft_rotor_hub", 9.0)}.get(namespace)
    params = load_parameters([path], namespace=namespace)
    assert params["num_blades"] == 3 and params["chord"] == 0.81
    if expected:
        assert (params["rotation_direction"], params["hub_frame_id"], params["radius"]) == expected
    else:   # root namespace: only the shared sections, the rest stay at their defaults
        assert params["hub_frame_id"] == "rotor_hub" and params["radius"] == 9.0


def test_later_file_and_later_section_win(tmp_path):
    """Check that the later file and the later section win.

    rcl merges every applying section in file order, whatever its specificity.
    """
    a = tmp_path / "a.yaml"
    a.write_text("/ns/rotor_dynamics:\n  ros__parameters: {chord: 0.6}\n"
                 "/**:\n  ros__parameters: {chord: 0.5}\n")
    assert read_parameter_file(a, namespace="ns")["chord"] == 0.5
    assert _rclpy_overrides(a, "/ns")["chord"] == 0.5
    b = tmp_path / "b.yaml"
    b.write_text("/**/rotor_dynamics:\n  ros__parameters: {chord: 0.7}\n")
    assert load_parameters([a, b], namespace="ns")["chord"] == 0.7


def test_no_applicable_section_and_bad_keys_are_refused(tmp_path):
    """Check that no applicable section and bad keys are refused.

    A file with only other namespaces' sections is an error naming the node and the sections
    (silently using defaults would fly the wrong rotor); a key rcl cannot parse is refused.
    """
    path = tmp_path / "other.yaml"
    path.write_text("/aft_rotor/rotor_dynamics:\n  ros__parameters: {chord: 0.6}\n")
    with pytest.raises(ParameterError,
                       match="no section applies to node /forward_rotor/rotor_dynamics"):
        load_parameters([path], namespace="forward_rotor")
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**/rotor_*:\n  ros__parameters: {chord: 0.6}\n")
    with pytest.raises(ParameterError, match="not a node name"):
        load_parameters([bad])


def test_shipped_tandem_configs_have_distinct_hub_frames():
    """The two CH-47 hubs are metres apart, so their wrenches need distinct frames."""
    fwd = load_parameters(["ch47_forward"], namespace="forward_rotor")
    aft = load_parameters(["ch47_aft"], namespace="aft_rotor")
    assert fwd["hub_frame_id"] != aft["hub_frame_id"]
    assert fwd["hub_position"][0] - aft["hub_position"][0] > 10.0


def test_evaluator_cli_applies_the_namespace_section(tmp_path):
    """Check that the evaluator CLI applies the namespace section.

    Through the CLI: `--namespace forward_rotor` with a tandem file writes the forward hub's
    frame id and radius, not the aft rotor's (the bug: every `*/rotor_dynamics` section was
    applied, so the last one in the file won).
    """
    from rosbags.highlevel import AnyReader
    from test_evaluate import FAST, TS, run_cli, write_bag

    bag = write_bag(tmp_path / "in", duration=0.3)
    path = tmp_path / "tandem.yaml"
    path.write_text(TANDEM)
    for ns, frame in (("forward_rotor", "forward_rotor_hub"), ("aft_rotor", "aft_rotor_hub")):
        out = tmp_path / f"out_{ns}"
        res = run_cli([bag, "-o", out, *FAST, "--params", path, "--namespace", ns, "--quiet"])
        assert res.returncode == 0, res.stderr
        with AnyReader([out], default_typestore=TS) as reader:
            conns = [c for c in reader.connections if c.topic == f"/{ns}/hub_wrench"]
            frames = {reader.deserialize(raw, c.msgtype).header.frame_id
                      for c, _, raw in reader.messages(connections=conns)}
        assert frames == {frame}


def test_set_reads_numbers_as_a_user_writes_them():
    """Check that --set reads numbers as a user writes them.

    `--set speed_of_sound=1.0e6` is a number, although YAML 1.1 reads `1.0e6` as a string;
    names and words stay strings, lists stay lists.
    """
    from rotor_dynamics.evaluate import parse_set

    got = parse_set(["speed_of_sound=1.0e6", "radius=1e1", "hinge_sequence=FPL",
                     "hub_position=[0, 0, 1.5]", "hub_frame_id=nan"])
    assert got == {"speed_of_sound": 1.0e6, "radius": 10.0, "hinge_sequence": "FPL",
                   "hub_position": [0, 0, 1.5], "hub_frame_id": "nan"}
    assert load_parameters([],
                           {"speed_of_sound": got["speed_of_sound"]})["speed_of_sound"] == 1.0e6
