"""The launch files, as far as is honest without `launch` (not installable in this venv).

Each file compiles; every executable of this package it names is a console script of setup.py
(so colcon installs it into lib/rotor_dynamics); every config file it names is shipped; the
launch arguments are the documented ones. Where launch_ros is importable (a real ROS install),
`generate_launch_description()` is called too; here that is reported, not silently skipped.
"""
from __future__ import annotations

import ast
import importlib.util
import re
from pathlib import Path

import pytest

from required_deps import skip_unless_optional

ROOT = Path(__file__).resolve().parent.parent
LAUNCH = ROOT / "launch"
FILES = {"rotor_dynamics.launch.py": {"namespace", "params_file", "use_sim_time",
                                      "publish_robot_description", "robot_state_publisher"},
         "tandem.launch.py": {"use_sim_time"}}


def _console_scripts() -> set[str]:
    text = (ROOT / "setup.py").read_text()
    return set(re.findall(r'"([\w-]+) = rotor_dynamics\.', text))


def _strings(tree) -> set[str]:
    return {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
            and isinstance(n.value, str)}


@pytest.mark.parametrize("name", sorted(FILES))
def test_launch_file_names_only_what_exists(name):
    source = (LAUNCH / name).read_text()
    tree = ast.parse(source, filename=name)
    compile(tree, name, "exec")
    strings = _strings(tree)
    assert "generate_launch_description" in {n.name for n in tree.body
                                             if isinstance(n, ast.FunctionDef)}
    scripts = _console_scripts()
    ours = {s for s in strings if s.startswith("rotor_dynamics_")
            or s.startswith("rotor-dynamics-")}
    assert ours and ours <= scripts, ours - scripts
    configs = {s for s in strings if s.endswith(".yaml")}
    assert configs and all((ROOT / "config" / c).is_file() for c in configs), configs
    declared = {n.args[0].value for n in ast.walk(tree) if isinstance(n, ast.Call)
                and getattr(n.func, "id", "") == "DeclareLaunchArgument"}
    assert declared == FILES[name]
    used = {n.args[0].value for n in ast.walk(tree) if isinstance(n, ast.Call)
            and getattr(n.func, "id", "") == "LaunchConfiguration"
            and isinstance(n.args[0], ast.Constant)}
    assert used <= declared, used - declared


def test_tandem_launch_gives_distinct_hub_frames():
    """Check that the tandem launch gives distinct hub frames.

    The two rotors of the tandem launch get distinct namespaces and, through their config
    files, distinct hub frames.
    """
    from rotor_dynamics.config import load_parameters

    tree = ast.parse((LAUNCH / "tandem.launch.py").read_text())
    rotors = next(ast.literal_eval(n.value) for n in tree.body if isinstance(n, ast.Assign)
                  and n.targets[0].id == "ROTORS")
    frames = {load_parameters([cfg], namespace=ns)["hub_frame_id"] for ns, cfg in rotors}
    assert len({ns for ns, _ in rotors}) == 2 and len(frames) == 2


def test_launch_files_are_installed_by_setup():
    text = (ROOT / "setup.py").read_text()
    assert '"share/" + package_name + "/launch"' in text and 'glob("launch/*.launch.py")' in text


@skip_unless_optional("launch_ros")
@pytest.mark.parametrize("name", sorted(FILES))
def test_generate_launch_description(name):
    spec = importlib.util.spec_from_file_location(name.replace(".", "_"), LAUNCH / name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.generate_launch_description().entities
