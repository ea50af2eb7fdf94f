#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Run every benchmark in bench/ (bench_*.py) one after the other and print their figures.

`make bench` runs this with the project's ROS environment (loopback discovery, own domain).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> int:
    rc = 0
    for script in sorted(HERE.glob("bench_*.py")):
        print(f"\n===== {script.name} =====", flush=True)
        r = subprocess.run([sys.executable, str(script)], cwd=HERE.parent)
        rc = rc or r.returncode
    return rc


if __name__ == "__main__":
    sys.exit(main())
