# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The docs build as ``make docs`` builds them (Sphinx, warnings as errors) and every link and
image within the site resolves; the generated reference covers every node and the nodes'
``--help`` prints their parameters instead of failing on a required one."""

from __future__ import annotations

import html.parser
import re
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest
from support.harness import REPO

from escvs_ros.cli.param_reference import node_schemas, parameters_page

#: The ``make docs`` command line, less its output directory (kept identical to the Makefile's).
SPHINX = ["-m", "sphinx", "-W", "--keep-going", "-b", "html", "docs"]


class _Links(html.parser.HTMLParser):
    """The href/src values and the ids of one HTML page."""

    def __init__(self) -> None:
        super().__init__()
        self.refs: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for k, v in attrs:
            if v is None:
                continue
            if k in ("href", "src"):
                self.refs.append(v)
            elif k == "id":
                self.ids.add(v)


def _parse(path: Path) -> _Links:
    p = _Links()
    p.feed(path.read_text(encoding="utf-8"))
    return p


def test_makefile_docs_target_is_the_tested_command():
    text = (REPO / "Makefile").read_text()
    m = re.search(r"^docs:.*\n((?:\t.*\n)+)", text, re.M)
    assert m, "Makefile has no docs target"
    assert "-m sphinx -W --keep-going -b html docs docs/_build/html" in m.group(1), m.group(1)
    assert "docs/_build/" in (REPO / ".gitignore").read_text().split()


def test_docs_build_without_warnings_and_internal_links_resolve(tmp_path: Path):
    out = tmp_path / "html"
    r = subprocess.run([sys.executable, *SPHINX, str(out), "-q", "-E", "-d", str(tmp_path / "doctrees")],
                       cwd=REPO, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, (r.stdout[-3000:], r.stderr[-5000:])
    pages = sorted(out.rglob("*.html"))
    assert len(pages) > 20 and (out / "reference" / "generated" / "parameters.html").exists()
    parsed = {p: _parse(p) for p in pages}
    broken = []
    for page, links in parsed.items():
        for ref in links.refs:
            u = urlsplit(ref)
            if u.scheme or u.netloc or ref.startswith(("mailto:", "javascript:")):
                continue            # external: not checked offline
            target = (page.parent / unquote(u.path)).resolve() if u.path else page
            if target.is_dir():
                target = target / "index.html"
            if not target.exists():
                broken.append(f"{page.relative_to(out)}: {ref} (no file)")
            elif u.fragment and target.suffix == ".html":
                ids = parsed[target].ids if target in parsed else _parse(target).ids
                if unquote(u.fragment) not in ids:
                    broken.append(f"{page.relative_to(out)}: {ref} (no anchor)")
    assert not broken, "\n".join(broken[:40])


def test_parameter_reference_lists_every_node_of_setup_py():
    """Every node executable of setup.py has its schema in the reference, every parameter a row."""
    setup = (REPO / "setup.py").read_text()
    nodes = re.findall(r"'(\w+) = (?:escvs_ros\.nodes|plant_sims\.nodes)[\w.]*:\w+'", setup)
    documented = {e for _, exes in node_schemas() for e in exes}
    missing = set(nodes) - documented
    assert nodes and not missing, sorted(missing)
    page = parameters_page()
    for schema, _ in node_schemas():
        section = page.split(f"## `{schema.node}`", 1)[1].split("\n## ", 1)[0]
        for name in schema.names:
            assert f"| `{name}` |" in section, (schema.node, name)


@pytest.mark.parametrize("cmd, node", [
    (["-m", "escvs_ros.nodes.controller", "--help"], "escvs_controller"),
    (["-m", "plant_sims.nodes", "quadcopter", "-h"], "quadcopter_sim"),
    (["-m", "escvs_ros.nodes.fault_injector", "--help"], "fault_injector"),
], ids=["controller", "quadcopter_sim", "fault_injector"])
def test_node_help_prints_parameters(cmd, node):
    """``controller --help`` used to stop with ``parameter 'escvs_controller.C' is required``."""
    schema = next(s for s, _ in node_schemas() if s.node == node)
    r = subprocess.run([sys.executable, *cmd], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert f"node '{node}'" in r.stdout and not r.stderr
    for s in schema.specs:
        assert re.search(rf"^  {re.escape(s.name)} \({s.kind}, ", r.stdout, re.M), s.name
    if node == "escvs_controller":
        assert "  C (double_array, required)" in r.stdout
        assert "  rate_hz (double, default 1000.0); range [1.0, 1000000.0]; unit Hz; run-time" in r.stdout


def test_your_robot_template_is_a_valid_params_file():
    """The how-to's template loads and validates as the controller and the objective node would."""
    from escvs_ros.schemas.controller import NODE_NAME, ControllerConfig
    from escvs_ros.schemas.files import load_params_files, node_params
    from escvs_ros.schemas.objective import NODE_NAME as OBJECTIVE_NODE
    from escvs_ros.schemas.objective import ObjectiveConfig

    sections = load_params_files([REPO / "docs" / "howto" / "your_robot.yaml"])
    cfg = ControllerConfig.from_values(node_params(sections, NODE_NAME))
    assert cfg.n == 3 and all(abs(x) < float("inf") for x in cfg.law.command_limit)
    ObjectiveConfig.from_values(node_params(sections, OBJECTIVE_NODE))
