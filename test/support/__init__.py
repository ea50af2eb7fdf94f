# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Shared machinery of the test suite (the fixtures in test/conftest.py use it; test modules
import it, never each other)."""
