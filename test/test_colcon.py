"""`colcon build` of the package in a temporary workspace gives what `ros2 run` needs.

The executable in lib/rotor_dynamics, the ament index marker, the share files; and it starts.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import required_deps
ROOT = Path(__file__).resolve().parent.parent
VENV_BIN = Path(sys.executable).parent
PACKAGE_FILES = ["package.xml", "setup.py", "setup.cfg", "LICENSE", "resource", "config", "launch",
                 "rotor_dynamics"]
DOMAIN = 64


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    colcon = VENV_BIN / "colcon"
    required_deps.require("colcon")   # fails if missing (skips only under the hatch)
    ws = tmp_path_factory.mktemp("colcon_ws")
    pkg = ws / "src" / "rotor_dynamics"
    pkg.mkdir(parents=True)
    for name in PACKAGE_FILES:            # the package only: no .venv, build, test caches
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, pkg / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
        else:
            shutil.copy2(src, pkg / name)
    env = dict(os.environ)
    env["PATH"] = f"{VENV_BIN}{os.pathsep}{env.get('PATH', '')}"
    res = subprocess.run([str(colcon), "build", "--base-paths", str(ws / "src")], cwd=ws, env=env,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    return ws


def test_install_layout(workspace):
    inst = workspace / "install" / "rotor_dynamics"
    exe = inst / "lib" / "rotor_dynamics" / "rotor_dynamics_node"
    assert exe.is_file() and os.access(exe, os.X_OK)
    assert (inst / "share" / "ament_index" / "resource_index" / "packages"
            / "rotor_dynamics").is_file()
    assert (inst / "share" / "rotor_dynamics" / "package.xml").is_file()
    assert (inst / "share" / "rotor_dynamics" / "LICENSE").is_file()
    launch = sorted(p.name for p in (inst / "share" / "rotor_dynamics"
                                     / "launch").glob("*.launch.py"))
    assert launch == ["rotor_dynamics.launch.py", "tandem.launch.py"]
    for script in ("rotor-dynamics-eval", "rotor-dynamics-demo", "rotor-dynamics-urdf",
                   # `ros2 run rotor_dynamics <script>`
                   "rotor-dynamics-modes", "rotor-dynamics-batch"):
        path = inst / "lib" / "rotor_dynamics" / script
        assert path.is_file() and os.access(path, os.X_OK), script
    shipped = sorted(p.name for p in (ROOT / "config").glob("*.yaml"))
    assert shipped and sorted(
        p.name for p in (inst / "share" / "rotor_dynamics" / "config").glob("*.yaml")) == shipped


def _sourced_env(workspace) -> dict:
    """Return the environment after `. install/setup.sh` (what a user's shell has)."""
    script = f". {workspace / 'install' / 'setup.sh'} && env -0"
    out = subprocess.run(["sh", "-c", script], capture_output=True, check=True, env={
        **os.environ, "PATH": f"{VENV_BIN}{os.pathsep}{os.environ.get('PATH', '')}"}).stdout
    env = dict(item.split("=", 1) for item in out.decode().split("\0") if "=" in item)
    env["ROS_DOMAIN_ID"] = str(DOMAIN)
    return env


def test_installed_package_is_the_one_imported(workspace):
    env = _sourced_env(workspace)
    code = ("import rotor_dynamics.node as n; "
            "from ament_index_python.packages import get_package_share_directory as g;"
            "from rotor_dynamics.config import config_dir; print(n.__file__); "
            "print(g('rotor_dynamics')); print(config_dir())")
    # cwd not the source tree: "" on sys.path would import it
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=60, cwd=workspace)
    assert res.returncode == 0, res.stderr
    node_file, share, cfg = res.stdout.split()
    inst = str(workspace / "install" / "rotor_dynamics")
    assert node_file.startswith(inst), node_file
    assert share.startswith(inst)
    assert cfg.startswith(inst)


def test_installed_evaluator_runs(workspace):
    """The colcon form of the evaluator CLI (`ros2 run rotor_dynamics rotor-dynamics-eval`)."""
    exe = (workspace / "install" / "rotor_dynamics" / "lib" / "rotor_dynamics"
           / "rotor-dynamics-eval")
    res = subprocess.run([str(exe), "--help"], env=_sourced_env(workspace), capture_output=True,
                         text=True, timeout=60, cwd=workspace)
    assert res.returncode == 0 and "--namespace" in res.stdout, res.stderr


def test_installed_executable_starts(workspace):
    inst = workspace / "install" / "rotor_dynamics"
    exe = inst / "lib" / "rotor_dynamics" / "rotor_dynamics_node"
    cfg = inst / "share" / "rotor_dynamics" / "config" / "uh60.yaml"
    log = workspace / "node.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen([str(exe), "--ros-args", "--params-file", str(cfg), "-p",
                                 "num_elements:=8"], env=_sourced_env(workspace), stdout=fh,
                                stderr=subprocess.STDOUT, cwd=workspace)
        try:
            deadline = time.monotonic() + 90.0   # a fresh install compiles the kernel first
            while time.monotonic() < deadline and "publishing at" not in log.read_text():
                assert proc.poll() is None, f"exited with {proc.returncode}:\n{log.read_text()}"
                time.sleep(0.2)
            time.sleep(1.0)
            assert proc.poll() is None, f"exited with {proc.returncode}:\n{log.read_text()}"
        finally:
            proc.send_signal(signal.SIGINT)
            try:
                rc = proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                rc = proc.wait()
    text = log.read_text()
    assert "publishing at" in text, text
    assert "Traceback" not in text, text
    assert rc == 0, f"exit code {rc} after SIGINT:\n{text}"
