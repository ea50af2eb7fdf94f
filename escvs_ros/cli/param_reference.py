# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Generate the docs' reference pages from the code: every node's parameters (from the schemas
the nodes declare), the ``~/state`` fields and every console tool's ``--help``.

``python -m escvs_ros.cli.param_reference OUT_DIR`` writes ``parameters.md``, ``state.md`` and
``cli.md`` into OUT_DIR (a file is rewritten only when its text changed). ``docs/conf.py``
calls :func:`write_reference` at every Sphinx build, so the pages cannot drift from the code.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from escvs_ros.schemas.controller import CONTROLLER_SCHEMA
from escvs_ros.schemas.injector import DELAY_SCHEMA, FAULT_SCHEMA, NOISE_SCHEMA
from escvs_ros.schemas.objective import OBJECTIVE_SCHEMA
from escvs_ros.schemas.params import Schema
from escvs_ros.schemas.recorder import RECORDER_SCHEMA
from escvs_ros.schemas.reference import schema_markdown

#: Width of the console tools' help in the generated page (argparse reads COLUMNS).
HELP_COLUMNS = 100


def node_schemas() -> list[tuple[Schema, tuple[str, ...]]]:
    """Every node's schema with the executables that run it, in the order of the reference."""
    from plant_sims import PLANTS
    from plant_sims.nodes import node_schema

    out: list[tuple[Schema, tuple[str, ...]]] = [
        (CONTROLLER_SCHEMA, ("controller", "lifecycle_controller")),
        (OBJECTIVE_SCHEMA, ("objective",)),
        (DELAY_SCHEMA, ("delay_injector",)),
        (NOISE_SCHEMA, ("noise_injector",)),
        (FAULT_SCHEMA, ("fault_injector",)),
        (RECORDER_SCHEMA, ("recorder",)),
    ]
    for name, cls in PLANTS.items():
        out.append((node_schema(cls), (name,)))
    return out


def parameters_page() -> str:
    """The Markdown page of every node's parameters."""
    parts = ["# Parameters", "",
             "Generated from the parameter schemas the nodes declare (`escvs_ros/schemas/`, the "
             "plants' `SCHEMA` and `plant_sims.nodes.NODE_SPECS`) at every docs build. *required*: no "
             "default, the params file must set it; *run-time*: `ros2 param set` may change it while "
             "the node runs. Every executable prints the same table with `--help`. A wrong value stops "
             "the node at start-up with one line naming the parameter, the value and what is allowed.",
             ""]
    for schema, exes in node_schemas():
        parts += [f"## `{schema.node}`", "", schema_markdown(schema, executables=exes)]
    return "\n".join(parts)


def state_page() -> str:
    """The Markdown page of the ``~/state`` fields of the controller and the plants."""
    from escvs_ros.nodes.controller import STATE_FIELDS, state_names
    from plant_sims import PLANTS

    names = [n for n, _ in STATE_FIELDS]
    expected = [n.replace("uhat.1", "uhat.<g>") for n in state_names(["<label>"], 2)]
    if names != expected:
        raise RuntimeError(f"controller STATE_FIELDS {names} do not match state_names() {expected}")
    parts = ["# `~/state` fields", "",
             "Generated at every docs build from `escvs_ros.nodes.controller.STATE_FIELDS` (checked "
             "against the names the node publishes) and the plants' `STATE_NAMES`.", "",
             "## Controller (`escvs_controller`)", "",
             "sensor_msgs/JointState, one message per output with the command's stamp; `name[i]` labels "
             "`position[i]`. `<label>` is the entry's axis (`torque.x` ...) or its index for an axis "
             "`none`. `~/state_batch` rows are `[sec, nanosec, <these fields>]`.", "",
             "| field | meaning |", "|---|---|"]
    parts += [f"| `{n}` | {d.replace('|', chr(92) + '|')} |" for n, d in STATE_FIELDS]
    parts += ["", "## Plants", "",
              "sensor_msgs/JointState `position` = the plant's state vector (MuJoCo: `qpos`, `qvel`, "
              "`act` of the model, named after its joints).", "",
              "| node | fields (unit) |", "|---|---|"]
    for name, cls in PLANTS.items():
        fields = ", ".join(f"`{n}`" + (f" ({u})" if u else "")
                           for n, u in zip(cls.STATE_NAMES, getattr(cls, "STATE_UNITS", ())))
        parts.append(f"| `{name}` | {fields or 'from the model'} |")
    return "\n".join(parts) + "\n"


def console_parsers() -> list[tuple[str, Callable[[], argparse.ArgumentParser]]]:
    """The console tools with an argparse parser, in the order of the reference."""
    from escvs_ros.cli import analyze, run, sim, sweep, tune, verify

    return [("escvs-sim", sim.build_parser), ("escvs-run", run.build_parser),
            ("escvs-analyze", analyze.build_parser), ("escvs-sweep", sweep.build_parser),
            ("escvs-tune", tune.build_parser), ("escvs-verify", verify.build_parser)]


def cli_page() -> str:
    """The Markdown page of every console tool's ``--help``."""
    parts = ["# Console tools", "",
             "Generated at every docs build from each tool's argument parser: the text `--help` "
             "prints. The nodes' `--help` prints their parameters (see the parameter reference).", ""]
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(HELP_COLUMNS)
    try:
        for prog, build in console_parsers():
            parts += [f"## `{prog}`", "", "```text", build().format_help().rstrip(), "```", ""]
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old
    return "\n".join(parts)


def write_reference(out_dir: Path) -> list[Path]:
    """Write the three reference pages into ``out_dir``; returns the files rewritten."""
    out_dir.mkdir(parents=True, exist_ok=True)
    changed = []
    for name, text in (("parameters.md", parameters_page()), ("state.md", state_page()),
                       ("cli.md", cli_page())):
        path = out_dir / name
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
            changed.append(path)
    return changed


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m escvs_ros.cli.param_reference OUT_DIR``."""
    ap = argparse.ArgumentParser(prog="python -m escvs_ros.cli.param_reference",
                                 description="Write the generated reference pages (parameters, ~/state, "
                                             "console tools) as Markdown into OUT_DIR.")
    ap.add_argument("out_dir", type=Path)
    args = ap.parse_args(argv)
    for p in write_reference(args.out_dir):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
