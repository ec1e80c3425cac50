"""ROS 2 parameter files (`node: ros__parameters: {...}` or `/**:`) without ROS.

Sections apply as rcl applies them to a node named `rotor_dynamics` in a namespace (DESIGN
§6a): `/NS/rotor_dynamics`, `/**/rotor_dynamics`, `/**` and the wildcard forms apply in
namespace NS, a bare `rotor_dynamics` only in the root namespace, `/other/rotor_dynamics`
never; several that apply are merged in file order.

Used by the offline evaluator, the demo and the tests; the node itself gets the same files
through `--ros-args --params-file`. Integers are accepted for double parameters (users write
`radius: 8`), as the schema's coercion does everywhere.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from .core.schema import ParameterError, validate

DEFAULT_NODE = "rotor_dynamics"
_TOKEN = re.compile(r"\w+", re.ASCII)


def config_dir() -> Path:
    """Return the shipped config/ directory.

    The ament share directory if installed, else the source tree.
    """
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
    """Return a path as given, or a shipped file by name (`uh60` or `uh60.yaml`)."""
    path = Path(name).expanduser()
    if path.exists():
        return path
    for cand in (config_dir() / str(name), config_dir() / f"{name}.yaml"):
        if cand.exists():
            return cand
    return path


def _section_pattern(key: str) -> re.Pattern[str]:
    """Return rcl's pattern over fully qualified names for a parameter-file section key.

    As rcl_yaml_param_parser and rclpy do (checked against rclpy in test/test_config.py): a
    key without a leading '/' is taken from the root ('rotor_dynamics' is
    '/rotor_dynamics'); '**' stands for any number of namespace tokens (none included) and
    '*' for exactly one token; every other token is a literal name of letters, digits and '_'.
    """
    full = key if key.startswith("/") else "/" + key
    tokens = full[1:].split("/")
    parts = []
    for tok in tokens:
        if tok == "**":
            parts.append(r"(?:/\w+)*")
        elif tok == "*":
            parts.append(r"/\w+")
        elif _TOKEN.fullmatch(tok):
            parts.append("/" + tok)
        else:
            raise ValueError(f"section '{key}' is not a node name: each token must be a name of "
                             "letters, digits and '_', '*' or '**'")
    return re.compile("".join(parts))


def fully_qualified_name(namespace: str, node_name: str = DEFAULT_NODE) -> str:
    """'/NS/rotor_dynamics' for a namespace given with or without slashes ('' or '/': root)."""
    ns = namespace.strip().strip("/")
    return f"/{ns}/{node_name}" if ns else f"/{node_name}"


def section_applies(key: str, namespace: str = "", node_name: str = DEFAULT_NODE) -> bool:
    """Whether a section keyed `key` applies to node `node_name` in `namespace` (DESIGN 6a)."""
    return _section_pattern(key).fullmatch(fully_qualified_name(namespace, node_name)) is not None


def read_parameter_file(path: str | Path, node_name: str = DEFAULT_NODE,
                        namespace: str = "") -> dict[str, Any]:
    """Return the parameters for `node_name` in `namespace` from a ROS 2 parameter file.

    Every section that applies is used, in file order, later ones overriding earlier ones, as
    rcl does; sections of other namespaces are left alone. The values are not yet validated.
    """
    path = resolve_config(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ParameterError(f"cannot read parameter file {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0]
        raise ParameterError(f"parameter file {path} is not valid YAML: {first}") from None
    if not isinstance(doc, dict):
        raise ParameterError(f"parameter file {path}: expected a mapping of node names")
    fqn = fully_qualified_name(namespace, node_name)
    out: dict[str, Any] = {}
    matched = False
    for key, body in doc.items():
        key_s = str(key)
        try:
            applies = section_applies(key_s, namespace, node_name)
        except ValueError as exc:
            raise ParameterError(f"parameter file {path}: {exc}") from None
        if applies:
            if not isinstance(body, dict) or "ros__parameters" not in body:
                raise ParameterError(f"parameter file {path}: '{key_s}' has no ros__parameters")
            out.update(body["ros__parameters"] or {})
            matched = True
    if not matched:
        sections = ", ".join(f"'{k}'" for k in doc) or "none"
        raise ParameterError(f"parameter file {path}: no section applies to node {fqn} "
                             f"(sections: {sections})")
    return out


def load_parameters(files=(), overrides: dict[str, Any] | None = None,
                    node_name: str = DEFAULT_NODE, namespace: str = "") -> dict[str, Any]:
    """Defaults, then each file in order, then overrides; validated by the one schema."""
    values: dict[str, Any] = {}
    for f in files:
        values.update(read_parameter_file(f, node_name, namespace))
    values.update(overrides or {})
    return validate(values)
