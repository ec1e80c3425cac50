"""ROS 2 parameter files (`node: ros__parameters: {...}` or `/**:`) without ROS.

Used by the offline evaluator, the demo and the tests; the node itself gets the same files
through `--ros-args --params-file`. Integers are accepted for double parameters (users write
`radius: 8`), as the schema's coercion does everywhere.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .core.schema import ParameterError, validate

DEFAULT_NODE = "rotor_dynamics"


def config_dir() -> Path:
    """The shipped config/ directory: the ament share directory if installed, else the source tree."""
    try:  # a real ROS install
        from ament_index_python.packages import get_package_share_directory  # type: ignore

        share = Path(get_package_share_directory("rotor_dynamics")) / "config"
        if share.is_dir():
            return share
    except Exception:  # noqa: BLE001 - not a ROS environment, or package not indexed
        pass
    here = Path(__file__).resolve().parent.parent / "config"
    if here.is_dir():
        return here
    import sys

    return Path(sys.prefix) / "share" / "rotor_dynamics" / "config"


def resolve_config(name: str | Path) -> Path:
    """A path as given, or a shipped file by name (`uh60` or `uh60.yaml`)."""
    path = Path(name).expanduser()
    if path.exists():
        return path
    for cand in (config_dir() / str(name), config_dir() / f"{name}.yaml"):
        if cand.exists():
            return cand
    return path


def read_parameter_file(path: str | Path, node_name: str = DEFAULT_NODE) -> dict[str, Any]:
    """The parameters that apply to `node_name` in a ROS 2 parameter file (not yet validated)."""
    path = resolve_config(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ParameterError(f"cannot read parameter file {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ParameterError(f"parameter file {path} is not valid YAML: {str(exc).splitlines()[0]}") from None
    if not isinstance(doc, dict):
        raise ParameterError(f"parameter file {path}: expected a mapping of node names")
    out: dict[str, Any] = {}
    matched = False
    for key, body in doc.items():
        key_s = str(key)
        if key_s in ("/**", node_name, "/" + node_name) or key_s.endswith("/" + node_name) or key_s.endswith("/**"):
            if not isinstance(body, dict) or "ros__parameters" not in body:
                raise ParameterError(f"parameter file {path}: '{key_s}' has no ros__parameters")
            out.update(body["ros__parameters"] or {})
            matched = True
    if not matched:
        raise ParameterError(f"parameter file {path}: no section for node '{node_name}' or '/**'")
    return out


def load_parameters(files=(), overrides: dict[str, Any] | None = None, node_name: str = DEFAULT_NODE) -> dict[str, Any]:
    """Defaults, then each file in order, then overrides; validated by the one schema."""
    values: dict[str, Any] = {}
    for f in files:
        values.update(read_parameter_file(f, node_name))
    values.update(overrides or {})
    return validate(values)
