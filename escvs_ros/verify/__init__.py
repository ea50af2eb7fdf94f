# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Monte-Carlo verification of a config over a region (``escvs-verify``): region files and
pass criteria (:mod:`.region`), runs and their resumable store (:mod:`.runs`), statistics
(:mod:`.stats`), report and figures (:mod:`.report`)."""
