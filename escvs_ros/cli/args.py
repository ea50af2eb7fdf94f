# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Command-line parsing shared by the console tools: argparse without ``SystemExit``."""

from __future__ import annotations

import argparse
from collections.abc import Sequence


def parse_or_exit_code(parser: argparse.ArgumentParser, argv: Sequence[str] | None, *,
                       usage_code: int) -> argparse.Namespace | int:
    """Parse ``argv`` (default ``sys.argv[1:]``) with ``parser``.

    Returns the parsed arguments, or the exit code argparse asked for once it has printed what
    it had to say: 0 after ``--help``, its own status (2) for a usage error, ``usage_code`` for
    an exit without an integer status. A tool's ``main`` returns that code instead of raising,
    so it can be called in-process (tests, other tools)."""
    try:
        return parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else usage_code
